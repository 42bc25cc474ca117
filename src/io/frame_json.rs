//! Reader of the frame JSON format (the schema of the reference cases in `tests/data/*.json`,
//! documented field by field in `docs/frame-format.md`), producing a validated
//! [`FrameModel`].
//!
//! Top-level keys (SI units; unknown keys such as `reference`, `name`, `layout` are ignored):
//! * `materials`: `{name: {"E": Pa, "G": Pa (or "nu": -), "rho": kg/m^3}}`.
//! * `sections`: `{name: {"A": m^2, "Iy": m^4, "Iz": m^4, "J": m^4, "Ip": m^4}}`; when the
//!   properties are missing they are computed from `"shape": "solid_rectangle"` with
//!   `"dy"`, `"dz"` (m) or `"shape": "solid_circle"` with `"d"` (m). `Ip` defaults to Iy + Iz.
//! * `nodes`: `[{"id": int, "xyz": [m, m, m], "frame": optional [[3], [3], [3]] local DoF axes}]`.
//! * `fixed`: `[{"node": id, "dofs": [1..6]}]` (1 = ux ... 6 = rz).
//! * `elements`: `[{"id", "nodes": [i, j], "section": name, "material": name, "vecxz": [3]}]`.
//! * `nodal_masses`: `[{"node": id, "m": [mx kg, my kg, mz kg, Ixx, Iyy, Izz kg m^2]}]`, optional
//!   `"inertia"` (full 3x3, kg m^2, replaces the diagonal) and `"offset"` ([3], m).
//! * `springs`: `[{"id", "nodes": [a, b], "dofs": [1..6], "k": [per dof, N/m or N m/rad]}]`
//!   or `"k"` as a full 6x6 matrix without `"dofs"`.
//! * `constraints`: `[{"slave": id, "linear_form": [{"slave_dof": 1..6,
//!   "terms": [[master id, master dof 1..6, coef]]}]}]`: `u_slave = sum coef * u_master`.
//! * optional `gravity` ([3], m/s^2) and `loads` (`[{"node": id, "values": [Fx, Fy, Fz, Mx, My, Mz]}]`,
//!   N and N m).

use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::Path;

use serde::Deserialize;

use crate::fe::{Beam, Constraint, FrameModel, Material, NodalMass, Node, Section, Spring, Term};

/// A frame file that cannot be read: one line naming the file and the problem.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: {message}")]
pub struct FrameJsonError {
    /// The file (or source name).
    pub file: String,
    /// What is wrong.
    pub message: String,
}

#[derive(Deserialize)]
struct FileJ {
    #[serde(default)]
    materials: BTreeMap<String, MatJ>,
    #[serde(default)]
    sections: BTreeMap<String, SecJ>,
    nodes: Vec<NodeJ>,
    #[serde(default)]
    fixed: Vec<FixedJ>,
    #[serde(default)]
    elements: Vec<ElemJ>,
    #[serde(default)]
    nodal_masses: Vec<MassJ>,
    #[serde(default)]
    springs: Vec<SpringJ>,
    #[serde(default)]
    constraints: Vec<ConJ>,
    #[serde(default)]
    gravity: Option<[f64; 3]>,
    #[serde(default)]
    loads: Vec<LoadJ>,
}

#[derive(Deserialize)]
struct MatJ {
    #[serde(rename = "E")]
    e: f64,
    #[serde(rename = "G")]
    g: Option<f64>,
    nu: Option<f64>,
    rho: f64,
}

#[derive(Deserialize)]
struct SecJ {
    shape: Option<String>,
    dy: Option<f64>,
    dz: Option<f64>,
    d: Option<f64>,
    #[serde(rename = "A")]
    a: Option<f64>,
    #[serde(rename = "Iy")]
    iy: Option<f64>,
    #[serde(rename = "Iz")]
    iz: Option<f64>,
    #[serde(rename = "J")]
    j: Option<f64>,
    #[serde(rename = "Ip")]
    ip: Option<f64>,
}

#[derive(Deserialize)]
struct NodeJ {
    id: usize,
    xyz: [f64; 3],
    frame: Option<[[f64; 3]; 3]>,
}

#[derive(Deserialize)]
struct FixedJ {
    node: usize,
    dofs: Vec<usize>,
}

#[derive(Deserialize)]
struct ElemJ {
    id: usize,
    #[serde(rename = "type")]
    kind: Option<String>,
    nodes: [usize; 2],
    section: String,
    material: String,
    vecxz: [f64; 3],
}

#[derive(Deserialize)]
struct MassJ {
    node: usize,
    m: Option<Vec<f64>>,
    inertia: Option<[[f64; 3]; 3]>,
    offset: Option<[f64; 3]>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum KJ {
    Diag(Vec<f64>),
    Full([[f64; 6]; 6]),
}

#[derive(Deserialize)]
struct SpringJ {
    #[serde(default)]
    id: usize,
    nodes: [usize; 2],
    dofs: Option<Vec<usize>>,
    k: KJ,
}

#[derive(Deserialize)]
struct ConJ {
    slave: usize,
    linear_form: Vec<LinJ>,
}

#[derive(Deserialize)]
struct LinJ {
    slave_dof: usize,
    terms: Vec<(usize, usize, f64)>,
}

#[derive(Deserialize)]
struct LoadJ {
    node: usize,
    values: [f64; 6],
}

/// Read and validate a frame file.
pub fn read_frame(path: &Path) -> Result<FrameModel, FrameJsonError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| FrameJsonError { file: file.clone(), message: format!("cannot read: {e}") })?;
    parse_frame(&text, &file)
}

fn dof1(what: &str, d: usize) -> Result<usize, String> {
    if (1..=6).contains(&d) {
        Ok(d - 1)
    } else {
        Err(format!("{what}: dof {d} is not in 1..6"))
    }
}

fn positive(what: String, v: f64) -> Result<f64, String> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!("{what} must be positive and finite, got {v}"))
    }
}

fn section(name: &str, s: &SecJ) -> Result<Section, String> {
    let base = match (s.shape.as_deref(), s.dy, s.dz, s.d) {
        (_, Some(dy), Some(dz), _) => Some(Section::solid_rectangle(
            name,
            positive(format!("section {name:?} dy"), dy)?,
            positive(format!("section {name:?} dz"), dz)?,
        )),
        (Some("solid_circle"), _, _, Some(d)) | (None, None, None, Some(d)) => {
            Some(Section::solid_circle(name, positive(format!("section {name:?} d"), d)?))
        }
        _ => None,
    };
    let get = |field: &str, v: Option<f64>, from: Option<f64>| -> Result<f64, String> {
        match v.or(from) {
            Some(x) => positive(format!("section {name:?} {field}"), x),
            None => Err(format!("section {name:?}: missing {field} (give it, or dy/dz or d)")),
        }
    };
    let a = get("A", s.a, base.as_ref().map(|b| b.a))?;
    let iy = get("Iy", s.iy, base.as_ref().map(|b| b.iy))?;
    let iz = get("Iz", s.iz, base.as_ref().map(|b| b.iz))?;
    let j = get("J", s.j, base.as_ref().map(|b| b.j))?;
    let ip = get("Ip", s.ip, Some(iy + iz))?;
    Ok(Section { name: name.to_string(), a, iy, iz, j, ip })
}

/// Parse and validate frame JSON text; `file` names the source in error messages.
pub fn parse_frame(text: &str, file: &str) -> Result<FrameModel, FrameJsonError> {
    let err = |message: String| FrameJsonError { file: file.to_string(), message };
    let fj: FileJ = serde_json::from_str(text).map_err(|e| err(format!("malformed JSON: {e}")))?;
    build(fj).map_err(err)
}

fn build(fj: FileJ) -> Result<FrameModel, String> {
    let mut model = FrameModel::default();
    let mut mat_ix = HashMap::new();
    for (name, m) in &fj.materials {
        let e = positive(format!("material {name:?} E"), m.e)?;
        let g = match (m.g, m.nu) {
            (Some(g), _) => positive(format!("material {name:?} G"), g)?,
            (None, Some(nu)) => positive(format!("material {name:?} G = E/(2(1+nu))"), e / (2.0 * (1.0 + nu)))?,
            (None, None) => return Err(format!("material {name:?}: missing G (or nu)")),
        };
        if !m.rho.is_finite() || m.rho < 0.0 {
            return Err(format!("material {name:?} rho must be non-negative and finite, got {}", m.rho));
        }
        mat_ix.insert(name.clone(), model.materials.len());
        model.materials.push(Material { name: name.clone(), e, g, rho: m.rho });
    }
    let mut sec_ix = HashMap::new();
    for (name, s) in &fj.sections {
        sec_ix.insert(name.clone(), model.sections.len());
        model.sections.push(section(name, s)?);
    }
    if fj.nodes.is_empty() {
        return Err("no nodes".into());
    }
    let mut ids = HashSet::new();
    for n in &fj.nodes {
        if !ids.insert(n.id) {
            return Err(format!("duplicate node id {}", n.id));
        }
        if n.xyz.iter().any(|c| !c.is_finite()) {
            return Err(format!("node {}: non-finite coordinate", n.id));
        }
        model.nodes.push(Node { id: n.id, xyz: n.xyz, frame: n.frame });
    }
    let node = |id: usize, what: String| -> Result<usize, String> {
        if ids.contains(&id) {
            Ok(id)
        } else {
            Err(format!("{what} names missing node {id}"))
        }
    };
    for f in &fj.fixed {
        node(f.node, "fixed".into())?;
        for &d in &f.dofs {
            model.fixed.push((f.node, dof1(&format!("fixed node {}", f.node), d)?));
        }
    }
    for e in &fj.elements {
        if let Some(k) = &e.kind {
            if k != "elastic_beam" {
                return Err(format!("element {}: unsupported type {k:?} (only \"elastic_beam\")", e.id));
            }
        }
        node(e.nodes[0], format!("element {}", e.id))?;
        node(e.nodes[1], format!("element {}", e.id))?;
        let material =
            *mat_ix.get(&e.material).ok_or_else(|| format!("element {}: unknown material {:?}", e.id, e.material))?;
        let section =
            *sec_ix.get(&e.section).ok_or_else(|| format!("element {}: unknown section {:?}", e.id, e.section))?;
        model.beams.push(Beam { id: e.id, nodes: e.nodes, section, material, vecxz: e.vecxz });
    }
    for (i, m) in fj.nodal_masses.iter().enumerate() {
        node(m.node, format!("nodal mass {i}"))?;
        let v = m.m.clone().unwrap_or_default();
        if v.len() != 6 && !(v.len() == 3 && m.inertia.is_some()) {
            return Err(format!(
                "nodal mass {i} (node {}): \"m\" must list 6 values [mx, my, mz, Ixx, Iyy, Izz]",
                m.node
            ));
        }
        if v.iter().any(|x| !x.is_finite() || *x < 0.0) {
            return Err(format!("nodal mass {i} (node {}): masses and inertias must be non-negative", m.node));
        }
        let mut inertia = [[0.0; 3]; 3];
        if v.len() == 6 {
            for d in 0..3 {
                inertia[d][d] = v[3 + d];
            }
        }
        if let Some(j) = m.inertia {
            inertia = j;
        }
        model.masses.push(NodalMass {
            node: m.node,
            mass: [v[0], v[1], v[2]],
            inertia,
            offset: m.offset.unwrap_or([0.0; 3]),
        });
    }
    for s in &fj.springs {
        node(s.nodes[0], format!("spring {}", s.id))?;
        node(s.nodes[1], format!("spring {}", s.id))?;
        let k = match (&s.k, &s.dofs) {
            (KJ::Full(k), None) => *k,
            (KJ::Diag(k), Some(dofs)) if k.len() == dofs.len() => {
                let mut m = [[0.0; 6]; 6];
                for (&d, &kv) in dofs.iter().zip(k) {
                    let d = dof1(&format!("spring {}", s.id), d)?;
                    m[d][d] += kv;
                }
                m
            }
            _ => {
                return Err(format!("spring {}: give \"dofs\" with one \"k\" per dof, or \"k\" as a 6x6 matrix", s.id))
            }
        };
        model.springs.push(Spring { id: s.id, nodes: s.nodes, k });
    }
    for c in &fj.constraints {
        node(c.slave, "constraint".into())?;
        for lf in &c.linear_form {
            let sd = dof1(&format!("constraint on node {}", c.slave), lf.slave_dof)?;
            let mut terms = Vec::new();
            for &(n, d, coef) in &lf.terms {
                node(n, format!("constraint on node {}", c.slave))?;
                terms.push(Term { node: n, dof: dof1(&format!("constraint on node {}", c.slave), d)?, coef });
            }
            model.constraints.push(Constraint { slave_node: c.slave, slave_dof: sd, terms: terms.into() });
        }
    }
    model.gravity = fj.gravity;
    for l in &fj.loads {
        node(l.node, "load".into())?;
        model.loads.push((l.node, l.values));
    }
    // singular mass: no density anywhere and no lumped masses
    let has_mass = model.masses.iter().any(|m| m.mass.iter().any(|&x| x > 0.0));
    if !has_mass {
        for b in &model.beams {
            let m = &model.materials[b.material];
            if m.rho <= 0.0 {
                return Err(format!(
                    "element {}: material {:?} has zero density and there is no nodal mass (singular mass matrix)",
                    b.id, m.name
                ));
            }
        }
    }
    model.validate().map_err(|e| e.to_string())?;
    crate::fe::Reduction::new(&model, &crate::fe::DofMap::new(&model).map_err(|e| e.to_string())?)
        .map_err(|e| e.to_string())?;
    Ok(model)
}

#[cfg(test)]
mod tests {
    use super::*;

    const MIN: &str = r#"{"materials": {"m": {"E": 2e11, "nu": 0.3, "rho": 7800}},
        "sections": {"r": {"shape": "solid_rectangle", "dy": 0.06, "dz": 0.04}, "c": {"d": 0.02}},
        "nodes": [{"id": 1, "xyz": [0, 0, 0]}, {"id": 2, "xyz": [1, 0, 0]}],
        "fixed": [{"node": 1, "dofs": [1, 2, 3, 4, 5, 6]}],
        "elements": [{"id": 1, "nodes": [1, 2], "section": "r", "material": "m", "vecxz": [0, 0, 1]}],
        "springs": [{"id": 1, "nodes": [1, 2], "dofs": [1, 4], "k": [10.0, 20.0]}],
        "constraints": [], "reference": {"anything": true}}"#;

    #[test]
    fn sections_from_dimensions_and_defaults() {
        let m = parse_frame(MIN, "min.json").unwrap();
        // serde_json's float parsing may differ from the literal by an ulp
        let same = |a: &Section, b: &Section| {
            let (x, y) = ([a.a, a.iy, a.iz, a.j, a.ip], [b.a, b.iy, b.iz, b.j, b.ip]);
            x.iter().zip(&y).all(|(p, q)| ((p - q) / q).abs() < 1e-14)
        };
        let r = m.sections.iter().find(|s| s.name == "r").unwrap();
        assert!(same(r, &Section::solid_rectangle("r", 0.06, 0.04)), "{r:?}");
        let c = m.sections.iter().find(|s| s.name == "c").unwrap();
        assert!(same(c, &Section::solid_circle("c", 0.02)), "{c:?}");
        assert!((m.materials[0].g - 2e11 / 2.6).abs() < 1e-3);
        assert_eq!(m.fixed.len(), 6);
        assert_eq!(m.springs[0].k[0][0], 10.0);
        assert_eq!(m.springs[0].k[3][3], 20.0);
    }

    #[test]
    fn errors_name_the_file_and_problem() {
        let e = parse_frame(&MIN.replace("\"dz\": 0.04", "\"dz\": -0.04"), "x.json").unwrap_err();
        assert!(e.to_string().starts_with("x.json: section \"r\" dz must be positive"), "{e}");
        let e = parse_frame(&MIN.replace("[1, 2], \"section\"", "[1, 9], \"section\""), "x.json").unwrap_err();
        assert_eq!(e.to_string(), "x.json: element 1 names missing node 9");
    }
}
