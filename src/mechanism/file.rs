//! The mechanism parameter file (`mechanisms/paquad.toml`): the 20 design parameters of
//! Table 3 and every constant the paper does not give. The default is the embedded file
//! ([`Mechanism::default`]); `--mechanism FILE` reads another one with the same keys.

use super::params::TABLE3;
use crate::kinematics::KinematicParams;
use serde::{Deserialize, Serialize};

/// The embedded default mechanism file.
pub const DEFAULT_TOML: &str = include_str!("../../mechanisms/paquad.toml");

/// A bad mechanism file or a bad override: one line naming the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FileError {
    /// TOML syntax, a missing or unknown key, or a value of the wrong type.
    #[error("{source_name}: {message}")]
    Parse { source_name: String, message: String },
    /// A value out of its physical range.
    #[error("{source_name}: field `{field}` = {value}: {why}")]
    Value { source_name: String, field: String, value: f64, why: String },
    /// A design override whose name is not a Table 3 parameter.
    #[error("unknown design parameter `{0}` (the 20 names of Table 3: d_sc, l_sd1, ..., l_hj)")]
    UnknownParameter(String),
}

/// The 20 design parameters of Table 3, m (see the file for each meaning).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct Design {
    pub d_sc: f64,
    pub l_sd1: f64,
    pub h_sd1: f64,
    pub b_sd1: f64,
    pub l_sd2: f64,
    pub h_sd2: f64,
    pub b_sd2: f64,
    pub l_b: f64,
    pub h_b: f64,
    pub b_b: f64,
    pub d_sj: f64,
    pub l_sj: f64,
    pub l_ip1: f64,
    pub h_ip1: f64,
    pub b_ip1: f64,
    pub l_ip2: f64,
    pub h_ip2: f64,
    pub b_ip2: f64,
    pub d_hj: f64,
    pub l_hj: f64,
}

impl Design {
    /// The Table 3 mean values.
    pub fn table3() -> Self {
        let mut d = Design::from_array([0.0; 20]);
        for (i, p) in TABLE3.iter().enumerate() {
            *d.get_mut(i) = p.mean;
        }
        d
    }

    /// The values in Table 3 order.
    pub fn to_array(&self) -> [f64; 20] {
        [
            self.d_sc, self.l_sd1, self.h_sd1, self.b_sd1, self.l_sd2, self.h_sd2, self.b_sd2, self.l_b, self.h_b,
            self.b_b, self.d_sj, self.l_sj, self.l_ip1, self.h_ip1, self.b_ip1, self.l_ip2, self.h_ip2, self.b_ip2,
            self.d_hj, self.l_hj,
        ]
    }

    /// From values in Table 3 order.
    pub fn from_array(v: [f64; 20]) -> Self {
        Design {
            d_sc: v[0],
            l_sd1: v[1],
            h_sd1: v[2],
            b_sd1: v[3],
            l_sd2: v[4],
            h_sd2: v[5],
            b_sd2: v[6],
            l_b: v[7],
            h_b: v[8],
            b_b: v[9],
            d_sj: v[10],
            l_sj: v[11],
            l_ip1: v[12],
            h_ip1: v[13],
            b_ip1: v[14],
            l_ip2: v[15],
            h_ip2: v[16],
            b_ip2: v[17],
            d_hj: v[18],
            l_hj: v[19],
        }
    }

    fn get_mut(&mut self, i: usize) -> &mut f64 {
        match i {
            0 => &mut self.d_sc,
            1 => &mut self.l_sd1,
            2 => &mut self.h_sd1,
            3 => &mut self.b_sd1,
            4 => &mut self.l_sd2,
            5 => &mut self.h_sd2,
            6 => &mut self.b_sd2,
            7 => &mut self.l_b,
            8 => &mut self.h_b,
            9 => &mut self.b_b,
            10 => &mut self.d_sj,
            11 => &mut self.l_sj,
            12 => &mut self.l_ip1,
            13 => &mut self.h_ip1,
            14 => &mut self.b_ip1,
            15 => &mut self.l_ip2,
            16 => &mut self.h_ip2,
            17 => &mut self.b_ip2,
            18 => &mut self.d_hj,
            _ => &mut self.l_hj,
        }
    }

    /// Set a parameter by its Table 3 name.
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), FileError> {
        let i =
            TABLE3.iter().position(|p| p.name == name).ok_or_else(|| FileError::UnknownParameter(name.to_string()))?;
        *self.get_mut(i) = value;
        Ok(())
    }

    /// Value of a parameter by its Table 3 name.
    pub fn get(&self, name: &str) -> Option<f64> {
        TABLE3.iter().position(|p| p.name == name).map(|i| self.to_array()[i])
    }
}

/// Geometric constants (m) the paper does not give (except `screw_length`, Table 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Geometry {
    /// a, base circle radius, m.
    pub base_radius: f64,
    /// d0 of eq. (4), m.
    pub d0: f64,
    /// e0 of eq. (4), m.
    pub e0: f64,
    /// Ball screw length (iE1 + iE2), m.
    pub screw_length: f64,
    /// Lowest actuator travel, m.
    pub stroke_min: f64,
    /// Highest actuator travel, m.
    pub stroke_max: f64,
    /// Ball screw lead p_h (eq. (15)), m per revolution.
    pub p_h: f64,
    /// Central screw lead p_hc (eqs. (4), (25)), m per revolution.
    pub p_hc: f64,
    /// Inner end radius of the in-part 1 beams, m.
    pub hub_radius_ip1: f64,
    /// Inner end radius of the in-part 2 beams, m.
    pub hub_radius_ip2: f64,
    /// First bar cross member, fraction of l_b below D_i.
    pub bar_row1: f64,
    /// Second bar cross member, fraction of l_b below D_i.
    pub bar_row2: f64,
    /// Half-width of the first bar cross member, m.
    pub bar_mid_half_width: f64,
    /// Half-width of the second bar cross member and of the R-joint lugs, m.
    pub bar_low_half_width: f64,
    /// Guide-rail column height, m.
    pub column_height: f64,
    /// Height of the central screw's top node R7N3 (carrying the out-part mass R8) above
    /// in-part 2, m.
    pub out_part_height: f64,
}

/// Material constants.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialData {
    /// Density, kg/m^3.
    pub rho: f64,
    /// Young's modulus, Pa.
    pub e: f64,
    /// Shear modulus, Pa.
    pub g: f64,
}

/// Lumped masses of the ATP (kg) and their principal inertias about u, v, w (kg m^2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct Masses {
    pub in_part1_mass: f64,
    pub in_part1_inertia: [f64; 3],
    pub in_part2_mass: f64,
    pub in_part2_inertia: [f64; 3],
    pub out_part_mass: f64,
    pub out_part_inertia: [f64; 3],
}

/// Joint and support stiffnesses.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stiffness {
    /// S-joint stiffness (x, y, z, global), N/m.
    pub s_joint: [f64; 3],
    /// Guide block lateral stiffness, N/m.
    pub guide_lateral: f64,
    /// Guide block tilt stiffness, N m/rad.
    pub guide_rotation: f64,
    /// Rail column section, tangential side, m.
    pub column_width: f64,
    /// Rail column section, radial side, m.
    pub column_depth: f64,
    /// Out-part vs in-part 2 torsional stiffness about w for `h_joint = "stiffened"`, N m/rad.
    pub h_joint_rotation: f64,
}

/// How the out-part's rotation about the central screw axis w is treated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum HJointMode {
    /// Eqs. (22)-(25) as joints between bodies: R joint R8-R5 free about w, cylindrical R5-R6,
    /// helical R6-R7 with lead p_hc. Has the low out-part rotation mode (issue 3).
    Faithful,
    /// The R joint R8-R5 locked about w (the out-part turns with in-part 2).
    Locked,
    /// A torsional spring `h_joint_rotation` between R8 and R5 about w.
    Stiffened,
    /// Eqs. (23)-(24) read literally: the axial translation and rotation of R5 and R6 and the
    /// rotation of R8 about w fixed to zero.
    Grounded,
}

/// How the guide rails are supported.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ColumnTop {
    /// Rail column fixed at the base, free at the top.
    Free,
    /// Rail column fixed at the base and at the top.
    Fixed,
    /// Guide blocks on rigid ground (no column).
    Rigid,
}

impl ColumnTop {
    /// `free`, `fixed` or `rigid`, as in the mechanism file.
    pub fn name(self) -> &'static str {
        match self {
            ColumnTop::Free => "free",
            ColumnTop::Fixed => "fixed",
            ColumnTop::Rigid => "rigid",
        }
    }

    /// Parse [`ColumnTop::name`].
    pub fn from_name(s: &str) -> Option<Self> {
        [ColumnTop::Free, ColumnTop::Fixed, ColumnTop::Rigid].into_iter().find(|c| c.name() == s)
    }
}

/// What holds each slider (carriage iE3, iE4 with the nut iN5) laterally (issue 11).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SliderSupport {
    /// Guide blocks at the carriage ends iN4, iN6, laterally `guide_lateral` in series with
    /// the rail column, plus yaw and tilt (the default before issue 11).
    #[default]
    Guides,
    /// The guides hold only the carriage's yaw and tilt; laterally the slider is carried by
    /// the ball screw alone (iE1, iE2 as one beam from the motor end to the bearing, the nut
    /// at q): a lateral stiffness that depends on the slider height, ~ L^3 / (q^3 (L - q)^2)
    /// for the fixed-pinned screw.
    Screw,
}

impl SliderSupport {
    /// `guides` or `screw`, as in the mechanism file.
    pub fn name(self) -> &'static str {
        match self {
            SliderSupport::Guides => "guides",
            SliderSupport::Screw => "screw",
        }
    }
}

/// How the out-part R8 is carried laterally (issue 11).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OutPartSupport {
    /// Eq. (23): the R joint R8-R5 shares the five DoFs other than the rotation about w (and
    /// that one too unless `h_joint` frees it): the out-part moves rigidly with in-part 2.
    #[default]
    Joint,
    /// The R joint R8-R5 shares only the axial translation along w (and the rotation about w
    /// as `h_joint` says); laterally and in tilt the out-part is carried by the central screw
    /// element R7E2 (diameter d_hj), clamped in in-part 1's nut R7N2 (eq. (25)): a departure
    /// from eq. (23) that puts d_hj in the lateral load path of the 34 kg out-part.
    Screw,
}

impl OutPartSupport {
    /// `joint` or `screw`, as in the mechanism file.
    pub fn name(self) -> &'static str {
        match self {
            OutPartSupport::Joint => "joint",
            OutPartSupport::Screw => "screw",
        }
    }
}

/// Modelling options.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Options {
    /// Treatment of the out-part rotation.
    pub h_joint: HJointMode,
    /// Rail column support.
    pub column_top: ColumnTop,
    /// What holds the sliders laterally (absent: `guides`).
    #[serde(default)]
    pub slider_support: SliderSupport,
    /// How the out-part is carried laterally (absent: `joint`).
    #[serde(default)]
    pub out_part_support: OutPartSupport,
    /// Elements per part beam (mesh refinement), >= 1.
    pub mesh: usize,
}

/// A parsed, validated mechanism file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct Mechanism {
    pub design: Design,
    pub geometry: Geometry,
    pub material: MaterialData,
    pub masses: Masses,
    pub stiffness: Stiffness,
    pub options: Options,
}

impl Default for Mechanism {
    /// The embedded `mechanisms/paquad.toml`.
    fn default() -> Self {
        Mechanism::from_toml_str(DEFAULT_TOML, "mechanisms/paquad.toml (embedded)")
            .expect("the embedded mechanism file is valid")
    }
}

impl Mechanism {
    /// Parse and validate a mechanism file's text; `source_name` names it in errors.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Self, FileError> {
        let m: Mechanism = toml::from_str(text).map_err(|e| FileError::Parse {
            source_name: source_name.to_string(),
            message: e.to_string().replace('\n', " ").split_whitespace().collect::<Vec<_>>().join(" "),
        })?;
        m.validate(source_name)?;
        Ok(m)
    }

    /// Read a mechanism file.
    pub fn from_file(path: &std::path::Path) -> Result<Self, FileError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| FileError::Parse { source_name: name.clone(), message: format!("cannot read: {e}") })?;
        Self::from_toml_str(&text, &name)
    }

    /// Check every value's range; the error names the field.
    pub fn validate(&self, source_name: &str) -> Result<(), FileError> {
        let bad = |field: &str, value: f64, why: &str| FileError::Value {
            source_name: source_name.to_string(),
            field: field.to_string(),
            value,
            why: why.to_string(),
        };
        let positive = |field: &str, v: f64| -> Result<(), FileError> {
            if !v.is_finite() || v <= 0.0 {
                Err(bad(field, v, "must be a finite value > 0"))
            } else {
                Ok(())
            }
        };
        let nonneg = |field: &str, v: f64| -> Result<(), FileError> {
            if !v.is_finite() || v < 0.0 {
                Err(bad(field, v, "must be a finite value >= 0"))
            } else {
                Ok(())
            }
        };
        // the composed field names are formatted on failure only: every evaluation with design
        // overrides validates ([`Mechanism::with_design`]), and the 29 `format!` of a passing
        // validation were 0.3 % of its instructions (callgrind of `paquad bench`)
        let positive_named = |field: &dyn Fn() -> String, v: f64| -> Result<(), FileError> {
            if !v.is_finite() || v <= 0.0 {
                positive(&field(), v)
            } else {
                Ok(())
            }
        };
        for (p, v) in TABLE3.iter().zip(self.design.to_array()) {
            positive_named(&|| format!("design.{}", p.name), v)?;
        }
        let g = &self.geometry;
        for (f, v) in [
            ("geometry.base_radius", g.base_radius),
            ("geometry.screw_length", g.screw_length),
            ("geometry.p_h", g.p_h),
            ("geometry.p_hc", g.p_hc),
            ("geometry.hub_radius_ip1", g.hub_radius_ip1),
            ("geometry.hub_radius_ip2", g.hub_radius_ip2),
            ("geometry.bar_row1", g.bar_row1),
            ("geometry.bar_row2", g.bar_row2),
            ("geometry.bar_mid_half_width", g.bar_mid_half_width),
            ("geometry.bar_low_half_width", g.bar_low_half_width),
            ("geometry.column_height", g.column_height),
        ] {
            positive(f, v)?;
        }
        for (f, v) in [("geometry.d0", g.d0), ("geometry.e0", g.e0)] {
            nonneg(f, v)?;
        }
        if !g.stroke_min.is_finite() {
            return Err(bad("geometry.stroke_min", g.stroke_min, "must be finite"));
        }
        if !(g.stroke_max > g.stroke_min) || g.stroke_max > g.screw_length {
            return Err(bad("geometry.stroke_max", g.stroke_max, "must exceed stroke_min and not exceed screw_length"));
        }
        if !(g.bar_row1 < g.bar_row2 && g.bar_row2 < 1.0) {
            return Err(bad("geometry.bar_row2", g.bar_row2, "need 0 < bar_row1 < bar_row2 < 1"));
        }
        let mt = &self.material;
        positive("material.rho", mt.rho)?;
        positive("material.e", mt.e)?;
        positive("material.g", mt.g)?;
        let ms = &self.masses;
        for (f, m, i) in [
            ("masses.in_part1", ms.in_part1_mass, ms.in_part1_inertia),
            ("masses.in_part2", ms.in_part2_mass, ms.in_part2_inertia),
            ("masses.out_part", ms.out_part_mass, ms.out_part_inertia),
        ] {
            positive_named(&|| format!("{f}_mass"), m)?;
            for v in i {
                positive_named(&|| format!("{f}_inertia"), v)?;
            }
        }
        let s = &self.stiffness;
        for v in s.s_joint {
            positive("stiffness.s_joint", v)?;
        }
        nonneg("stiffness.guide_lateral", s.guide_lateral)?;
        nonneg("stiffness.guide_rotation", s.guide_rotation)?;
        positive("stiffness.column_width", s.column_width)?;
        positive("stiffness.column_depth", s.column_depth)?;
        nonneg("stiffness.h_joint_rotation", s.h_joint_rotation)?;
        if self.options.mesh == 0 || self.options.mesh > 64 {
            return Err(bad("options.mesh", self.options.mesh as f64, "must be in 1..=64"));
        }
        // Geometry that the builder needs to be consistent.
        let d = &self.design;
        if g.hub_radius_ip1 >= d.l_ip1 / 2.0 {
            return Err(bad("geometry.hub_radius_ip1", g.hub_radius_ip1, "must be below l_ip1 / 2"));
        }
        if g.hub_radius_ip2 >= d.l_ip2 / 2.0 {
            return Err(bad("geometry.hub_radius_ip2", g.hub_radius_ip2, "must be below l_ip2 / 2"));
        }
        nonneg("geometry.out_part_height", g.out_part_height)?;
        if d.l_hj <= g.out_part_height + g.e0 + 0.5 * g.p_hc.abs() {
            return Err(bad(
                "design.l_hj",
                d.l_hj,
                "the central screw must reach in-part 1 for |gamma| <= pi (l_hj > out_part_height + e0 + p_hc / 2)",
            ));
        }
        Ok(())
    }

    /// The constants of the inverse kinematics: a, b_1 = l_ip1/2, b_2 = l_ip2/2, l = l_b,
    /// d0, e0, p_hc and the stroke.
    pub fn kinematics(&self) -> KinematicParams {
        KinematicParams {
            a: self.geometry.base_radius,
            b1: self.design.l_ip1 / 2.0,
            b2: self.design.l_ip2 / 2.0,
            l: self.design.l_b,
            d0: self.geometry.d0,
            e0: self.geometry.e0,
            p_hc: self.geometry.p_hc,
            q_min: self.geometry.stroke_min,
            q_max: self.geometry.stroke_max,
        }
    }

    /// A copy with design overrides `(Table 3 name, value)` applied and validated.
    pub fn with_design(&self, overrides: &[(&str, f64)]) -> Result<Self, FileError> {
        let mut m = self.clone();
        for (name, v) in overrides {
            m.design.set(name, *v)?;
        }
        m.validate("the design overrides")?;
        Ok(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_file_parses_with_table3_values() {
        let m = Mechanism::default();
        assert_eq!(m.design, Design::table3());
    }

    #[test]
    fn unknown_key_and_bad_value_name_the_field() {
        let t = DEFAULT_TOML.replace("[geometry]", "[geometry]\nd00 = 1.0");
        let e = Mechanism::from_toml_str(&t, "x.toml").unwrap_err().to_string();
        assert!(e.contains("d00"), "{e}");
        let t = DEFAULT_TOML.replace("h_b   = 0.16", "h_b   = -0.16");
        let e = Mechanism::from_toml_str(&t, "x.toml").unwrap_err().to_string();
        assert!(e.contains("design.h_b"), "{e}");
        // the names composed on failure only ([`Mechanism::validate`])
        let t = DEFAULT_TOML.replace("in_part1_mass = 13.13", "in_part1_mass = 0.0");
        let e = Mechanism::from_toml_str(&t, "x.toml").unwrap_err().to_string();
        assert!(e.contains("masses.in_part1_mass"), "{e}");
        let t =
            DEFAULT_TOML.replace("out_part_inertia = [0.348, 0.348, 0.681]", "out_part_inertia = [0.348, -1, 0.681]");
        let e = Mechanism::from_toml_str(&t, "x.toml").unwrap_err().to_string();
        assert!(e.contains("masses.out_part_inertia"), "{e}");
        assert!(matches!(Mechanism::default().with_design(&[("foo", 1.0)]), Err(FileError::UnknownParameter(_))));
    }
}
