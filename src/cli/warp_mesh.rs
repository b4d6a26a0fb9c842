//! `vplanet warp-mesh`: writes a Bourke `.data` warp mesh for a spherical-mirror set-up.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;

use vplanet::render::warp::MirrorSetup;

/// Arguments of `vplanet warp-mesh`. Lengths in metres, in the dome frame: origin at the
/// dome centre on the spring line, x right, y front, z zenith (docs/rendering.md).
#[derive(Debug, Args)]
pub struct WarpMeshArgs {
    /// Output file (.data); written to a temporary name and renamed.
    #[arg(long, value_name = "FILE.data")]
    out: PathBuf,
    /// Mesh nodes, COLUMNSxROWS.
    #[arg(long, default_value = "64x36")]
    nodes: String,
    /// Projector aspect, W:H (or a number).
    #[arg(long, default_value = "16:9")]
    aspect: String,
    /// Dome radius, m.
    #[arg(long, allow_hyphen_values = true)]
    dome_radius: Option<f64>,
    /// Mirror radius, m.
    #[arg(long, allow_hyphen_values = true)]
    mirror_radius: Option<f64>,
    /// Mirror centre X,Y,Z, m.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    mirror_centre: Option<String>,
    /// Projector lens position X,Y,Z, m (the projector aims at the mirror centre).
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    projector: Option<String>,
    /// Throw ratio (distance / image width).
    #[arg(long, allow_hyphen_values = true)]
    throw_ratio: Option<f64>,
    /// Vertical lens shift: normalised image y of the optical axis (0 centre, -1 bottom).
    #[arg(long, allow_hyphen_values = true)]
    lens_shift: Option<f64>,
    /// Exponent of the brightness compensation (1 physical, 0 none).
    #[arg(long, allow_hyphen_values = true)]
    intensity_exponent: Option<f64>,
}

fn triple(flag: &str, s: &str) -> Result<[f64; 3]> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("{flag} {s}: expected three numbers X,Y,Z (metres)"))?;
    match v.as_slice() {
        [x, y, z] => Ok([*x, *y, *z]),
        _ => bail!("{flag} {s}: expected three numbers X,Y,Z (metres)"),
    }
}

/// `W:H` or a plain number.
pub fn parse_aspect(s: &str) -> Result<f64> {
    let a = match s.split_once(':') {
        Some((w, h)) => {
            let (w, h): (f64, f64) = (w.trim().parse()?, h.trim().parse()?);
            w / h
        }
        None => s.trim().parse()?,
    };
    if !(a.is_finite() && (0.25..=4.0).contains(&a)) {
        bail!("--aspect {s}: allowed 0.25 ..= 4 (width / height)");
    }
    Ok(a)
}

pub fn run(a: &WarpMeshArgs) -> Result<()> {
    let d = MirrorSetup::default();
    let setup = MirrorSetup {
        dome_radius_m: a.dome_radius.unwrap_or(d.dome_radius_m),
        mirror_radius_m: a.mirror_radius.unwrap_or(d.mirror_radius_m),
        mirror_centre_m: match &a.mirror_centre {
            Some(s) => triple("--mirror-centre", s)?,
            None => d.mirror_centre_m,
        },
        projector_m: match &a.projector {
            Some(s) => triple("--projector", s)?,
            None => d.projector_m,
        },
        throw_ratio: a.throw_ratio.unwrap_or(d.throw_ratio),
        lens_shift_y: a.lens_shift.unwrap_or(d.lens_shift_y),
        intensity_exponent: a.intensity_exponent.unwrap_or(d.intensity_exponent),
    };
    let (nx, ny) = a
        .nodes
        .split_once('x')
        .and_then(|(x, y)| Some((x.parse::<usize>().ok()?, y.parse::<usize>().ok()?)))
        .with_context(|| format!("--nodes {}: expected COLUMNSxROWS, e.g. 64x36", a.nodes))?;
    let aspect = parse_aspect(&a.aspect).with_context(|| format!("--aspect {}", a.aspect))?;
    let mesh = setup.mesh(nx, ny, aspect)?;
    let drawn = mesh.nodes.iter().filter(|n| n.is_drawn()).count();
    let tmp = a.out.with_extension("data.tmp");
    std::fs::write(&tmp, mesh.to_data_string())
        .with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, &a.out)
        .with_context(|| format!("cannot rename {} to {}", tmp.display(), a.out.display()))?;
    eprintln!(
        "wrote {} ({nx}x{ny} nodes, {drawn} drawn, aspect {aspect:.4})",
        a.out.display()
    );
    Ok(())
}
