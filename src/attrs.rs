//! Per-entity attributes from a TOML file (`--attrs FILE.toml`): selectors choose model
//! entities by kind, layer, name, id or bounding region, and set their MCP, merge
//! tolerance, physical name, largest triangle area or remove flag (thesis §2.1.1.2 and §3.5); `[[point]]` tables
//! ask for refinement at points in space.
//!
//! ```toml
//! # every face on layer COPPER: depth 7 and a physical name
//! [[entity]]
//! kind = "face"
//! layer = "COPPER"
//! mcp = 7
//! physical = "copper"
//!
//! # edges inside a box: cells at most 0.05 mm wide along them
//! [[entity]]
//! kind = "edge"
//! region = [10.0, 0.0, 20.0, 5.0]
//! mcp_size = 0.05
//!
//! # the dielectric under the patch: triangles of at most 0.01 mm²
//! [[entity]]
//! kind = "face"
//! layer = "SUBSTRATE"
//! max_area = 0.01
//!
//! # mounting holes drawn as faces: no triangles
//! [[entity]]
//! kind = "face"
//! layer = "DRILL"
//! remove = true
//!
//! [[point]]
//! at = [12.5, 3.0]
//! mcp = 9
//! ```
//!
//! Rules: a selector matches an entity when every key it gives matches (`kind` is one of
//! `face`, `edge`, `vertex`; `layer` and `name` compare exactly with the entity's source
//! layer and name; `id` is the entity's index as `qdconvert inspect` lists it; `region`
//! `[xmin, ymin, xmax, ymax]` holds the entity's bounding box). Later tables override
//! earlier ones. Unknown keys, wrong types and out-of-range values are errors naming the
//! line; a selector that matches nothing is reported as a warning.

use crate::model::{Attrs, Mcp, Model, RefinePoint};
use qdconvert_geom::{BBox, P2};
use serde::Deserialize;

/// A parsed attributes file.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AttrsFile {
    /// Entity rules, applied in order.
    #[serde(default)]
    pub entity: Vec<EntityRule>,
    /// Refinement points.
    #[serde(default)]
    pub point: Vec<PointRule>,
}

/// Which kind of entity a rule selects.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// Faces.
    Face,
    /// Edges.
    Edge,
    /// Vertices.
    Vertex,
}

/// One `[[entity]]` table: a selector and the attributes to set.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EntityRule {
    /// Entity kind; all kinds when absent.
    pub kind: Option<Kind>,
    /// Source layer.
    pub layer: Option<String>,
    /// Source name.
    pub name: Option<String>,
    /// Entity index (per kind, as `qdconvert inspect` lists them).
    pub id: Option<usize>,
    /// `[xmin, ymin, xmax, ymax]`: the entity's bounding box must lie inside.
    pub region: Option<[f64; 4]>,
    /// MCP as a depth.
    pub mcp: Option<u8>,
    /// MCP as a length (eq. 2.1).
    pub mcp_size: Option<f64>,
    /// Merge tolerance in [0, 0.5).
    pub merge_tol: Option<f64>,
    /// Physical group name.
    pub physical: Option<String>,
    /// Faces: produce no triangles.
    pub remove: Option<bool>,
    /// Faces: the largest triangle area, drawing units squared (as `--max-area`).
    pub max_area: Option<f64>,
}

/// One `[[point]]` table.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointRule {
    /// Where.
    pub at: [f64; 2],
    /// MCP as a depth.
    pub mcp: Option<u8>,
    /// MCP as a length.
    pub mcp_size: Option<f64>,
}

/// A bad attributes file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AttrsError {
    /// TOML syntax, an unknown key or a wrong type (the message names the line).
    #[error("{file}: {message}")]
    Parse {
        /// The file.
        file: String,
        /// The parser's message, with line and column.
        message: String,
    },
    /// A value out of range.
    #[error("{file}: {what} #{index}: {message}")]
    Value {
        /// The file.
        file: String,
        /// `entity` or `point`.
        what: &'static str,
        /// 1-based table index.
        index: usize,
        /// What is wrong.
        message: String,
    },
}

impl AttrsFile {
    /// Parses and checks a file's text; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<AttrsFile, AttrsError> {
        let a: AttrsFile = toml::from_str(text).map_err(|e| AttrsError::Parse {
            file: file.to_string(),
            message: e.to_string().trim_end().to_string(),
        })?;
        let bad = |what, index, message: String| AttrsError::Value {
            file: file.to_string(),
            what,
            index,
            message,
        };
        for (i, r) in a.entity.iter().enumerate() {
            if r.mcp.is_some() && r.mcp_size.is_some() {
                return Err(bad(
                    "entity",
                    i + 1,
                    "give mcp or mcp_size, not both".into(),
                ));
            }
            if let Some(s) = r.mcp_size {
                if !(s > 0.0 && s.is_finite()) {
                    return Err(bad(
                        "entity",
                        i + 1,
                        format!("mcp_size {s} is not a positive length"),
                    ));
                }
            }
            if let Some(m) = r.merge_tol {
                if !(0.0..0.5).contains(&m) {
                    return Err(bad(
                        "entity",
                        i + 1,
                        format!("merge_tol {m} is outside [0, 0.5)"),
                    ));
                }
            }
            if let Some(p) = &r.physical {
                if p.is_empty() || p.contains('"') {
                    return Err(bad(
                        "entity",
                        i + 1,
                        format!("physical name {p:?} is empty or has a double quote"),
                    ));
                }
            }
            if let Some(g) = r.region {
                if !(g.iter().all(|v| v.is_finite()) && g[0] <= g[2] && g[1] <= g[3]) {
                    return Err(bad(
                        "entity",
                        i + 1,
                        format!("region {g:?} is not [xmin, ymin, xmax, ymax]"),
                    ));
                }
            }
            if let Some(a) = r.max_area {
                if !(a > 0.0 && a.is_finite()) {
                    return Err(bad(
                        "entity",
                        i + 1,
                        format!("max_area {a} is not a positive finite area"),
                    ));
                }
                if r.kind != Some(Kind::Face) {
                    return Err(bad(
                        "entity",
                        i + 1,
                        "max_area applies to faces only: add kind = \"face\"".into(),
                    ));
                }
            }
            if r.remove.is_some() && r.kind != Some(Kind::Face) {
                return Err(bad(
                    "entity",
                    i + 1,
                    "remove applies to faces only: add kind = \"face\"".into(),
                ));
            }
        }
        for (i, p) in a.point.iter().enumerate() {
            if !(p.at[0].is_finite() && p.at[1].is_finite()) {
                return Err(bad("point", i + 1, format!("at {:?} is not finite", p.at)));
            }
            match (p.mcp, p.mcp_size) {
                (Some(_), Some(_)) => {
                    return Err(bad("point", i + 1, "give mcp or mcp_size, not both".into()))
                }
                (None, None) => return Err(bad("point", i + 1, "needs mcp or mcp_size".into())),
                (_, Some(s)) if !(s > 0.0 && s.is_finite()) => {
                    return Err(bad(
                        "point",
                        i + 1,
                        format!("mcp_size {s} is not a positive length"),
                    ))
                }
                _ => {}
            }
        }
        Ok(a)
    }

    /// Applies the rules to a model; returns one warning per rule that matched nothing.
    pub fn apply(&self, model: &mut Model) -> Vec<String> {
        let mut warnings = Vec::new();
        let face_boxes: Vec<BBox> = (0..model.faces.len())
            .map(|f| face_bbox(model, f))
            .collect();
        let edge_boxes: Vec<BBox> = (0..model.edges.len())
            .map(|e| edge_bbox(model, e))
            .collect();
        for (i, r) in self.entity.iter().enumerate() {
            let mut hits = 0usize;
            let inside = |b: &BBox| {
                r.region.is_none_or(|g| {
                    b.min.x >= g[0] && b.min.y >= g[1] && b.max.x <= g[2] && b.max.y <= g[3]
                })
            };
            let matches = |kind: Kind, idx: usize, o: &crate::model::Origin, b: &BBox| {
                r.kind.is_none_or(|k| k == kind)
                    && r.id.is_none_or(|id| id == idx)
                    && r.layer
                        .as_ref()
                        .is_none_or(|l| o.layer.as_deref() == Some(l.as_str()))
                    && r.name
                        .as_ref()
                        .is_none_or(|n| o.name.as_deref() == Some(n.as_str()))
                    && inside(b)
            };
            for (fi, f) in model.faces.iter_mut().enumerate() {
                if matches(Kind::Face, fi, &f.origin, &face_boxes[fi]) {
                    set(&mut f.attrs, r);
                    hits += 1;
                }
            }
            for (ei, e) in model.edges.iter_mut().enumerate() {
                if matches(Kind::Edge, ei, &e.origin, &edge_boxes[ei]) {
                    set(&mut e.attrs, r);
                    hits += 1;
                }
            }
            for (vi, v) in model.vertices.iter_mut().enumerate() {
                let b = BBox::of_points([v.pos]);
                if matches(Kind::Vertex, vi, &v.origin, &b) {
                    set(&mut v.attrs, r);
                    hits += 1;
                }
            }
            if hits == 0 {
                warnings.push(format!("attributes entity #{} matches no entity", i + 1));
            }
        }
        for p in &self.point {
            let mcp = match (p.mcp, p.mcp_size) {
                (Some(d), _) => Mcp::Depth(d),
                (_, Some(s)) => Mcp::Length(s),
                _ => continue,
            };
            model.refine_points.push(RefinePoint {
                at: P2::new(p.at[0], p.at[1]),
                mcp,
            });
        }
        warnings
    }
}

fn set(a: &mut Attrs, r: &EntityRule) {
    if let Some(d) = r.mcp {
        a.mcp = Some(Mcp::Depth(d));
    }
    if let Some(s) = r.mcp_size {
        a.mcp = Some(Mcp::Length(s));
    }
    if let Some(m) = r.merge_tol {
        a.merge_tol = Some(m);
    }
    if let Some(p) = &r.physical {
        a.physical = Some(p.clone());
    }
    if let Some(x) = r.remove {
        a.remove = x;
    }
    if let Some(x) = r.max_area {
        a.max_area = Some(x);
    }
}

fn edge_bbox(m: &Model, e: usize) -> BBox {
    let edge = &m.edges[e];
    let c = &m.curves[edge.curve.0 as usize];
    let scale = c.bbox().diagonal();
    BBox::of_points(
        c.flatten(edge.t0, edge.t1, scale * 1e-3)
            .into_iter()
            .map(|(_, p)| p),
    )
}

fn face_bbox(m: &Model, f: usize) -> BBox {
    let mut b = BBox::EMPTY;
    for u in &m.faces[f].outer.uses {
        b = b.union(edge_bbox(m, u.edge.0 as usize));
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ModelBuilder;

    #[test]
    fn unknown_key_names_its_line() {
        let e = AttrsFile::parse("[[entity]]\nkind = \"face\"\nmcq = 3\n", "a.toml").unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("a.toml") && msg.contains("line 3") && msg.contains("mcq"),
            "{msg}"
        );
    }

    #[test]
    fn values_checked() {
        assert!(AttrsFile::parse("[[entity]]\nmerge_tol = 0.7\n", "a").is_err());
        assert!(AttrsFile::parse("[[entity]]\nremove = true\n", "a").is_err());
        assert!(AttrsFile::parse("[[point]]\nat = [0.0, 1.0]\n", "a").is_err());
        assert!(AttrsFile::parse("[[entity]]\nkind = \"solid\"\n", "a").is_err());
        // a largest area: positive and finite, for faces
        for bad in ["0.0", "-1.0", "inf", "nan"] {
            let t = format!("[[entity]]\nkind = \"face\"\nmax_area = {bad}\n");
            let e = AttrsFile::parse(&t, "a").unwrap_err().to_string();
            assert!(e.contains("max_area"), "{bad}: {e}");
        }
        let e = AttrsFile::parse("[[entity]]\nmax_area = 1.0\n", "a").unwrap_err();
        assert!(e.to_string().contains("faces only"), "{e}");
    }

    #[test]
    fn selectors_apply() {
        let mut b = ModelBuilder::new();
        let (outer, _) = b.polygon(&[
            P2::new(0., 0.),
            P2::new(4., 0.),
            P2::new(4., 4.),
            P2::new(0., 4.),
        ]);
        let hole = b.circle(P2::new(1.0, 1.0), 0.5);
        b.face(outer, vec![hole.clone()]);
        let f = b.face(hole, vec![]);
        b.face_mut(f).origin.layer = Some("DRILL".into());
        let mut m = b.build().unwrap();
        let a = AttrsFile::parse(
            "[[entity]]\nkind = \"face\"\nlayer = \"DRILL\"\nremove = true\n\
             [[entity]]\nkind = \"face\"\nid = 0\nmax_area = 0.25\n\
             [[entity]]\nkind = \"edge\"\nregion = [0.0, 0.0, 2.0, 2.0]\nmcp = 6\nphysical = \"rim\"\n\
             [[entity]]\nname = \"nothing\"\nmcp = 1\n\
             [[point]]\nat = [3.0, 3.0]\nmcp_size = 0.01\n",
            "t.toml",
        )
        .unwrap();
        let w = a.apply(&mut m);
        assert!(m.faces[1].attrs.remove && !m.faces[0].attrs.remove);
        assert_eq!(m.faces[0].attrs.max_area, Some(0.25));
        assert_eq!(m.faces[1].attrs.max_area, None);
        assert_eq!(
            m.edges[4].attrs.mcp,
            Some(Mcp::Depth(6)),
            "the circle lies in the region"
        );
        assert_eq!(m.edges[0].attrs.mcp, None, "a square side does not");
        assert_eq!(m.refine_points.len(), 1);
        assert_eq!(w.len(), 1, "{w:?}");
    }
}
