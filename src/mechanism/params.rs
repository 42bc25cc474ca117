//! The 20 structural design parameters of the paper's Table 3.

/// One row of Table 3: a design parameter with its name, meaning, unit, nominal (mean) value
/// and the "standard variance" the paper lists (the variance, in m^2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesignParameter {
    /// Name as in Table 3 (`d_sc`, `l_sd1`, ...), used by `--set NAME=VALUE` and study files.
    pub name: &'static str,
    pub description: &'static str,
    /// Unit of the value (SI).
    pub unit: &'static str,
    /// Mean (nominal) value of Table 3, m.
    pub mean: f64,
    /// Variance listed in Table 3 (the paper's column is x 1e-5), m^2.
    pub table3_variance: f64,
}

const fn p(name: &'static str, description: &'static str, mean: f64, var_e5: f64) -> DesignParameter {
    DesignParameter { name, description, unit: "m", mean, table3_variance: var_e5 * 1e-5 }
}

/// Table 3 of the paper, in its order (left column then right column).
pub const TABLE3: [DesignParameter; 20] = [
    p("d_sc", "Screw diameter", 0.025, 0.2091),
    p("l_sd1", "Horizontal length of slider", 0.285, 27.17),
    p("h_sd1", "Horizontal height of slider", 0.085, 2.417),
    p("b_sd1", "Horizontal width of slider", 0.278, 25.85),
    p("l_sd2", "Vertical length of slider", 0.096, 3.083),
    p("h_sd2", "Vertical height of slider", 0.115, 4.424),
    p("b_sd2", "Vertical width of slider", 0.12, 4.817),
    p("l_b", "Bar length", 0.205, 3.515),
    p("h_b", "Bar height", 0.16, 2.141),
    p("b_b", "Bar width", 0.12, 1.204),
    p("d_sj", "S joint diameter", 0.09, 0.677),
    p("l_sj", "S joint length", 0.13, 1.413),
    p("l_ip1", "Length of in-part 1", 0.63, 33.19),
    p("h_ip1", "Height of in-part 1", 0.04, 0.535),
    p("b_ip1", "Width of in-part 1", 0.23, 4.42),
    p("l_ip2", "Length of in-part 2", 0.63, 33.19),
    p("h_ip2", "Height of in-part 2", 0.37, 45.80),
    p("b_ip2", "Width of in-part 2", 0.04, 0.535),
    p("d_hj", "H joint diameter", 0.02, 0.134),
    p("l_hj", "H joint length", 0.25, 5.227),
];

/// Look up a Table 3 parameter by name.
pub fn design_parameter(name: &str) -> Option<&'static DesignParameter> {
    TABLE3.iter().find(|p| p.name == name)
}
