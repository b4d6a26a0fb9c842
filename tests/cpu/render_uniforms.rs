//! Each pass's constants (`render::gpu::uniforms::layouts`) against their WGSL twins,
//! parsed by naga (the version wgpu uses): the struct's size, its members' names and
//! byte offsets in order, and the `u32` constants its enum members are written as.
//! Every mismatch is reported at once.

use vplanet::render::gpu::uniforms::{UniformLayout, layouts};
use vplanet::render::shaders;
use wgpu::naga;

/// What naga says of one uniform's WGSL side.
struct WgslLayout {
    size: usize,
    members: Vec<(String, usize)>,
    module: naga::Module,
}

fn wgsl_layout(u: &UniformLayout) -> Result<WgslLayout, String> {
    let src = shaders::compose(u.shader).map_err(|e| e.to_string())?;
    let module = naga::front::wgsl::parse_str(&src).map_err(|e| e.emit_to_string(&src))?;
    let (_, ty) = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(u.wgsl_struct))
        .ok_or_else(|| format!("no struct {}", u.wgsl_struct))?;
    let naga::TypeInner::Struct { members, span } = &ty.inner else {
        return Err(format!("{} is not a struct", u.wgsl_struct));
    };
    let members = members
        .iter()
        .map(|m| (m.name.clone().unwrap_or_default(), m.offset as usize))
        .collect();
    let size = *span as usize;
    Ok(WgslLayout {
        size,
        members,
        module,
    })
}

/// The value of the WGSL constant `name` of `module`, if it is a `u32` literal.
fn wgsl_constant(module: &naga::Module, name: &str) -> Option<u32> {
    let (_, c) = module
        .constants
        .iter()
        .find(|(_, c)| c.name.as_deref() == Some(name))?;
    match module.global_expressions[c.init] {
        naga::Expression::Literal(naga::Literal::U32(v)) => Some(v),
        _ => None,
    }
}

fn mismatches(u: &UniformLayout) -> Vec<String> {
    let what = format!("{} in {}", u.wgsl_struct, u.shader);
    let wgsl = match wgsl_layout(u) {
        Ok(w) => w,
        Err(e) => return vec![format!("{what}: {e}")],
    };
    let mut out = Vec::new();
    if wgsl.size != u.size {
        out.push(format!("{what}: WGSL {} bytes, Rust {}", wgsl.size, u.size));
    }
    let rust: Vec<(String, usize)> = u
        .members
        .iter()
        .map(|(n, o)| ((*n).to_owned(), *o))
        .collect();
    if wgsl.members != rust {
        out.push(format!(
            "{what}: members (name, offset)\n  WGSL {:?}\n  Rust {rust:?}",
            wgsl.members
        ));
    }
    for (name, value) in u.constants {
        match wgsl_constant(&wgsl.module, name) {
            Some(v) if v == *value => {}
            found => out.push(format!(
                "{what}: constant {name}: WGSL {found:?}, Rust {value}"
            )),
        }
    }
    out
}

#[test]
fn uniforms_match_their_wgsl_structs() {
    let all = layouts();
    assert!(
        all.len() >= 4,
        "expected every pass's constants, found {}",
        all.len()
    );
    let failures: Vec<String> = all.iter().flat_map(mismatches).collect();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The test above does catch a moved member: a layout with two members swapped fails.
#[test]
fn a_swapped_member_is_caught() {
    let mut u = layouts().into_iter().next().expect("the view constants");
    let mut members = u.members.to_vec();
    members.swap(1, 2);
    u.members = Box::leak(members.into_boxed_slice());
    assert!(!mismatches(&u).is_empty());
}
