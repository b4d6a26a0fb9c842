//! Paul Bourke's warp mesh format (`.data`, ASCII), parsed and checked.
//!
//! ```text
//! 2                 mesh type: 2 = rectangular (1 = polar is refused)
//! nx ny             nodes per row, rows
//! x y u v i         nx·ny lines, row by row with x fastest, the first row at the bottom
//! ```
//! - `x ∈ [−aspect, aspect]`, `y ∈ [−1, 1]`: normalised projector coordinates, y up.
//! - `u, v ∈ [0, 1]`: texture coordinates into the domemaster, `v = 0` at the image's
//!   bottom (the front of the dome).
//! - `i`: multiplies the (linear) RGB colour.
//! - A node with `i < 0` or `u`, `v` outside `[0, 1]` is not drawn (nor is any triangle
//!   that uses it).
//!
//! Conventions and the checks made are in `docs/rendering.md` ("Spherical-mirror warp").

use std::path::{Path, PathBuf};

/// Fewest and most nodes per side (`nx`, `ny`). Bourke's meshes have 30..=200 per side;
/// 4096 refuses nonsense sizes before any allocation.
pub const NODES_PER_SIDE: std::ops::RangeInclusive<usize> = 2..=4096;
/// Largest |x| accepted: the projector aspect (x ∈ [−aspect, aspect]) of any real
/// projector is at most 4 (32:9), plus a margin for rounding in the file.
pub const MAX_ABS_X: f32 = 4.0 + 1e-3;
/// Largest |y| accepted: y ∈ [−1, 1], plus a margin for rounding in the file.
pub const MAX_ABS_Y: f32 = 1.0 + 1e-3;
/// Largest intensity accepted: `i` multiplies the colour and the format's range is
/// [0, 1]; a small margin for rounding in the file.
pub const MAX_INTENSITY: f32 = 1.0 + 1e-3;

/// One mesh node.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WarpNode {
    /// Projector x, normalised (`[−aspect, aspect]`).
    pub x: f32,
    /// Projector y, normalised, up (`[−1, 1]`).
    pub y: f32,
    /// Domemaster texture u (0 = left).
    pub u: f32,
    /// Domemaster texture v (0 = bottom = front of the dome).
    pub v: f32,
    /// Intensity multiplier of the linear RGB colour; `< 0` = not drawn.
    pub intensity: f32,
}

impl WarpNode {
    /// Whether the node is drawn: `i >= 0` and `u`, `v` inside `[0, 1]`.
    pub fn is_drawn(&self) -> bool {
        self.intensity >= 0.0 && (0.0..=1.0).contains(&self.u) && (0.0..=1.0).contains(&self.v)
    }
}

/// A rectangular warp mesh: `nx × ny` nodes, row-major from the bottom row.
#[derive(Clone, Debug, PartialEq)]
pub struct WarpMesh {
    /// Nodes per row.
    pub nx: usize,
    /// Rows.
    pub ny: usize,
    /// `nx · ny` nodes, x fastest, bottom row first.
    pub nodes: Vec<WarpNode>,
}

/// What is wrong with a mesh file, with the line it was found on.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// The file could not be read.
    #[error("warp mesh {path}: cannot read it: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A problem on one line.
    #[error("warp mesh {path}:{line}: {what}")]
    Line {
        /// The file (or `<text>` for in-memory sources).
        path: PathBuf,
        /// 1-based line number (the line after the last one for a missing line).
        line: usize,
        /// What is wrong, with the value and the allowed range.
        what: String,
    },
}

impl WarpMesh {
    /// Reads and checks a `.data` file.
    pub fn load(path: &Path) -> Result<Self, MeshError> {
        let text = std::fs::read_to_string(path).map_err(|source| MeshError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parses mesh text; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self, MeshError> {
        let err = |line: usize, what: String| MeshError::Line {
            path: path.to_owned(),
            line,
            what,
        };
        // Blank lines are skipped anywhere; every other line must be what the format
        // says. Line numbers are those of the file.
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(k, l)| (k + 1, l.trim()))
            .filter(|(_, l)| !l.is_empty());
        let end_line = text.lines().count() + 1;

        let (n, l) = lines
            .next()
            .ok_or_else(|| err(1, "empty file: expected the mesh type (2) on line 1".into()))?;
        let kind: i64 = parse_fields::<i64>(l, 1, "the mesh type")
            .map_err(|w| err(n, w.to_string()))?
            .remove(0);
        match kind {
            2 => {}
            1 => {
                return Err(err(
                    n,
                    "mesh type 1 (polar) is not supported; only type 2 (rectangular) \
                     meshes are read (Bourke's tools write both; export type 2)"
                        .into(),
                ));
            }
            other => {
                return Err(err(
                    n,
                    format!("unsupported mesh type {other}; allowed: 2 (rectangular)"),
                ));
            }
        }

        let (n, l) = lines
            .next()
            .ok_or_else(|| err(end_line, "missing the line `nx ny`".into()))?;
        let dims = parse_fields::<i64>(l, 2, "`nx ny`").map_err(|w| err(n, w.to_string()))?;
        let side = |name: &str, v: i64| -> Result<usize, MeshError> {
            let ok = usize::try_from(v)
                .ok()
                .filter(|s| NODES_PER_SIDE.contains(s));
            ok.ok_or_else(|| {
                err(
                    n,
                    format!(
                        "{name} = {v} is out of range; allowed {}..={} nodes",
                        NODES_PER_SIDE.start(),
                        NODES_PER_SIDE.end()
                    ),
                )
            })
        };
        let nx = side("nx", dims[0])?;
        let ny = side("ny", dims[1])?;
        let count = nx * ny;

        let mut nodes = Vec::with_capacity(count);
        for (n, l) in lines.by_ref() {
            if nodes.len() == count {
                return Err(err(
                    n,
                    format!("wrong node count: more node lines than nx·ny = {nx}·{ny} = {count}"),
                ));
            }
            let f = parse_fields::<f32>(l, 5, "`x y u v i`").map_err(|w| err(n, w.to_string()))?;
            let node = WarpNode {
                x: f[0],
                y: f[1],
                u: f[2],
                v: f[3],
                intensity: f[4],
            };
            check_node(&node).map_err(|w| err(n, w.to_string()))?;
            nodes.push(node);
        }
        if nodes.len() != count {
            return Err(err(
                end_line,
                format!(
                    "wrong node count: {} node lines, nx·ny = {nx}·{ny} = {count} expected",
                    nodes.len()
                ),
            ));
        }
        Ok(Self { nx, ny, nodes })
    }

    /// The projector aspect the mesh was made for: its largest |x| (x ∈ [−aspect,
    /// aspect]).
    pub fn aspect(&self) -> f32 {
        self.nodes.iter().map(|n| n.x.abs()).fold(0.0, f32::max)
    }

    /// The node at column `ix`, row `iy` (row 0 at the bottom).
    pub fn node(&self, ix: usize, iy: usize) -> &WarpNode {
        &self.nodes[iy * self.nx + ix]
    }

    /// Writes the mesh in the `.data` format (type 2), one node per line.
    pub fn to_data_string(&self) -> String {
        let mut s = String::with_capacity(self.nodes.len() * 48 + 16);
        s.push_str("2\n");
        s.push_str(&format!("{} {}\n", self.nx, self.ny));
        for p in &self.nodes {
            s.push_str(&format!(
                "{:.6} {:.6} {:.6} {:.6} {:.6}\n",
                p.x, p.y, p.u, p.v, p.intensity
            ));
        }
        s
    }

    /// Triangle indices of the drawn cells: two triangles per cell, a triangle only when
    /// its three nodes are drawn ([`WarpNode::is_drawn`]).
    pub fn triangle_indices(&self) -> Vec<u32> {
        let mut out = Vec::with_capacity((self.nx - 1) * (self.ny - 1) * 6);
        let at = |ix: usize, iy: usize| (iy * self.nx + ix) as u32;
        for iy in 0..self.ny - 1 {
            for ix in 0..self.nx - 1 {
                let (a, b, c, d) = (
                    at(ix, iy),
                    at(ix + 1, iy),
                    at(ix, iy + 1),
                    at(ix + 1, iy + 1),
                );
                for tri in [[a, b, c], [c, b, d]] {
                    if tri.iter().all(|&k| self.nodes[k as usize].is_drawn()) {
                        out.extend_from_slice(&tri);
                    }
                }
            }
        }
        out
    }

    /// An identity mesh for a square projector: the domemaster shown unchanged
    /// (`u = (x + 1)/2`, `v = (y + 1)/2`), intensity `intensity` everywhere.
    pub fn identity(nx: usize, ny: usize, intensity: f32) -> Self {
        let mut nodes = Vec::with_capacity(nx * ny);
        for iy in 0..ny {
            for ix in 0..nx {
                let u = ix as f32 / (nx - 1) as f32;
                let v = iy as f32 / (ny - 1) as f32;
                nodes.push(WarpNode {
                    x: 2.0 * u - 1.0,
                    y: 2.0 * v - 1.0,
                    u,
                    v,
                    intensity,
                });
            }
        }
        Self { nx, ny, nodes }
    }
}

/// What is wrong with one line of a mesh file (the text of [`MeshError::Line`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
enum LineError {
    /// Not the number of fields the line must have.
    #[error("expected {want} number(s) {what}, found {found} field(s): {line:?}")]
    FieldCount {
        want: usize,
        what: &'static str,
        found: usize,
        line: String,
    },
    /// A field that is not a number.
    #[error("field {index} of {what} is not a number: {word:?}")]
    NotANumber {
        index: usize,
        what: &'static str,
        word: String,
    },
    /// A node value that is infinite or NaN.
    #[error("{name} = {value} is not a finite number")]
    NotFinite { name: &'static str, value: f32 },
    /// A node value outside its range.
    #[error("{name} = {value} is out of range; allowed {allowed}")]
    OutOfRange {
        name: &'static str,
        value: f32,
        allowed: &'static str,
    },
}

/// Splits `line` into exactly `want` numbers, or says what is wrong.
fn parse_fields<T: std::str::FromStr>(
    line: &str,
    want: usize,
    what: &'static str,
) -> Result<Vec<T>, LineError> {
    let words: Vec<&str> = line.split_whitespace().collect();
    if words.len() != want {
        return Err(LineError::FieldCount {
            want,
            what,
            found: words.len(),
            line: line.to_owned(),
        });
    }
    words
        .iter()
        .enumerate()
        .map(|(k, w)| {
            w.parse::<T>().map_err(|_| LineError::NotANumber {
                index: k + 1,
                what,
                word: (*w).to_owned(),
            })
        })
        .collect()
}

fn check_node(p: &WarpNode) -> Result<(), LineError> {
    for (name, value) in [
        ("x", p.x),
        ("y", p.y),
        ("u", p.u),
        ("v", p.v),
        ("i", p.intensity),
    ] {
        if !value.is_finite() {
            return Err(LineError::NotFinite { name, value });
        }
    }
    let out_of_range = |name, value, allowed| {
        Err(LineError::OutOfRange {
            name,
            value,
            allowed,
        })
    };
    if p.x.abs() > MAX_ABS_X {
        return out_of_range("x", p.x, "[-aspect, aspect] with aspect <= 4");
    }
    if p.y.abs() > MAX_ABS_Y {
        return out_of_range("y", p.y, "[-1, 1]");
    }
    if p.intensity > MAX_INTENSITY {
        return out_of_range("i", p.intensity, "<= 1 (i < 0 marks a node not drawn)");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<WarpMesh, MeshError> {
        WarpMesh::parse(text, Path::new("m.data"))
    }

    fn refusal(text: &str) -> String {
        parse(text).expect_err("must be refused").to_string()
    }

    #[test]
    fn reads_a_small_mesh_and_round_trips() {
        let m = WarpMesh::identity(3, 2, 0.75);
        let text = m.to_data_string();
        let back = parse(&text).unwrap();
        assert_eq!(back.nx, 3);
        assert_eq!(back.ny, 2);
        assert_eq!(back.nodes.len(), 6);
        assert_eq!(back.node(2, 1).u, 1.0);
        assert_eq!(back.node(0, 0).intensity, 0.75);
        // 2 cells, 2 triangles each, all nodes drawn.
        assert_eq!(back.triangle_indices().len(), 2 * 2 * 3);
    }

    #[test]
    fn undrawn_nodes_drop_their_triangles() {
        let mut m = WarpMesh::identity(3, 3, 1.0);
        m.nodes[4].intensity = -1.0; // the centre node touches all 4 cells
        // Each cell has two triangles; the centre is a corner of both triangles of the
        // cells (0,0): [a b c][c b d] with d = centre, so 1 of them; check by count.
        let drawn = m.triangle_indices();
        assert!(drawn.chunks(3).all(|t| !t.contains(&4)));
        // Cells: (0,0) centre is d -> only [a b c] survives; (1,0) centre is c -> none;
        // (0,1) centre is b -> none; (1,1) centre is a -> [c b d] survives.
        assert_eq!(drawn.len(), 2 * 3);
        m.nodes[4].intensity = 1.0;
        m.nodes[4].u = 1.5;
        assert_eq!(m.triangle_indices().len(), 2 * 3);
    }

    #[test]
    fn malformed_meshes_are_refused_with_line_and_reason() {
        let e = refusal("");
        assert!(e.contains("m.data:1") && e.contains("empty"), "{e}");
        let e = refusal("1\n2 2\n");
        assert!(e.contains("m.data:1") && e.contains("polar"), "{e}");
        let e = refusal("3\n2 2\n");
        assert!(
            e.contains("m.data:1") && e.contains("unsupported mesh type 3"),
            "{e}"
        );
        let e = refusal("2\n1 5\n");
        assert!(
            e.contains("m.data:2") && e.contains("nx = 1") && e.contains("2..=4096"),
            "{e}"
        );
        let e = refusal("2\n2 x\n");
        assert!(e.contains("m.data:2") && e.contains("not a number"), "{e}");
        let good = "-1 -1 0 0 1\n1 -1 1 0 1\n-1 1 0 1 1\n1 1 1 1 1\n";
        assert!(parse(&format!("2\n2 2\n{good}")).is_ok());
        // Too few nodes: reported after the last line.
        let e = refusal("2\n2 2\n-1 -1 0 0 1\n1 -1 1 0 1\n-1 1 0 1 1\n");
        assert!(
            e.contains("m.data:6") && e.contains("wrong node count: 3"),
            "{e}"
        );
        // Too many.
        let e = refusal(&format!("2\n2 2\n{good}0 0 0 0 1\n"));
        assert!(
            e.contains("m.data:7") && e.contains("more node lines"),
            "{e}"
        );
        // Non-numeric, missing fields, NaN, out of range.
        let e = refusal("2\n2 2\n-1 -1 0 zero 1\n");
        assert!(
            e.contains("m.data:3") && e.contains("field 4") && e.contains("\"zero\""),
            "{e}"
        );
        let e = refusal("2\n2 2\n-1 -1 0 0\n");
        assert!(e.contains("m.data:3") && e.contains("expected 5"), "{e}");
        let e = refusal("2\n2 2\n-1 -1 0 NaN 1\n");
        assert!(e.contains("m.data:3") && e.contains("not a finite"), "{e}");
        let e = refusal("2\n2 2\n-1 -1 0 0 1\n1 -1.5 1 0 1\n");
        assert!(e.contains("m.data:4") && e.contains("y = -1.5"), "{e}");
        let e = refusal("2\n2 2\n-1 -1 0 0 1\n1 -1 1 0 1\n-1 1 0 1 2\n");
        assert!(e.contains("m.data:5") && e.contains("i = 2"), "{e}");
        let e = refusal("2\n2 2\n9 -1 0 0 1\n");
        assert!(e.contains("m.data:3") && e.contains("x = 9"), "{e}");
        // u, v outside [0, 1] and i < 0 are legal: such nodes are just not drawn.
        assert!(parse("2\n2 2\n-1 -1 -0.5 0 1\n1 -1 1 0 -1\n-1 1 0 1 1\n1 1 1 1 1\n").is_ok());
    }
}
