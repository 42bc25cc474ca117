//! The figures of a results directory, parsed as XML: each is produced, is a well-formed SVG
//! document, and holds what it must show (panels, accepted levels, units, points, bars, the
//! reliability picture, the workspace map with the pose marked), counted against the study's
//! own tables.

use std::path::{Path, PathBuf};

use crate::common::{csv, fresh, num, ok, paquad};

/// The SVG file `path`, parsed: (element name, its text) for every element.
struct Svg {
    elements: Vec<(String, String, Vec<(String, String)>)>,
}

impl Svg {
    fn read(path: &Path) -> Svg {
        let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let doc = roxmltree::Document::parse(&text)
            .unwrap_or_else(|e| panic!("{}: not well-formed XML: {e}", path.display()));
        assert_eq!(doc.root_element().tag_name().name(), "svg", "{}: root is not <svg>", path.display());
        let elements = doc
            .descendants()
            .filter(|n| n.is_element())
            .map(|n| {
                let text: String = n.children().filter_map(|c| c.text()).collect();
                let attrs = n.attributes().map(|a| (a.name().to_string(), a.value().to_string())).collect();
                (n.tag_name().name().to_string(), text, attrs)
            })
            .collect();
        Svg { elements }
    }

    fn count(&self, tag: &str) -> usize {
        self.elements.iter().filter(|e| e.0 == tag).count()
    }

    fn texts(&self) -> Vec<&str> {
        self.elements.iter().filter(|e| e.0 == "text").map(|e| e.1.trim()).collect()
    }

    fn has_text(&self, s: &str) -> bool {
        self.texts().iter().any(|t| t.contains(s))
    }

    /// Elements `tag` whose `attr` contains `value`.
    fn with_attr(&self, tag: &str, attr: &str, value: &str) -> usize {
        self.elements.iter().filter(|e| e.0 == tag && e.2.iter().any(|(k, v)| k == attr && v.contains(value))).count()
    }
}

fn smoke() -> PathBuf {
    let dir = fresh("figures-smoke");
    ok(&paquad(&["run", "studies/smoke.toml", "--out", dir.to_str().unwrap(), "--force", "--quiet"]));
    dir
}

#[test]
fn every_figure_of_a_paquad_study_is_a_well_formed_svg_showing_what_it_must() {
    let dir = smoke();
    let plots = dir.join("plots");
    let (_, acc) = csv(&dir.join("accuracy.csv"));

    // Accuracy by order: one panel per metric with its Table 4 level, the orders run (1, 2) on
    // the x axis, one marker per finite value (plus the legend's).
    for resp in ["f1", "f2"] {
        let s = Svg::read(&plots.join(format!("accuracy_{resp}.svg")));
        for panel in [
            "RS (accepted > 0.9)",
            "RAAE (accepted < 0.2)",
            "RMAE (accepted < 0.3)",
            "NRMSE = RMSE / sd (accepted < 0.2)",
            "RMSE (response unit)",
        ] {
            assert!(s.has_text(panel), "accuracy_{resp}: no panel {panel}: {:?}", s.texts());
        }
        assert_eq!(s.texts().iter().filter(|t| **t == "order").count(), 5, "an x axis per panel");
        for o in ["1", "2"] {
            assert!(s.texts().contains(&o), "accuracy_{resp}: no tick for order {o}");
        }
        assert!(!s.texts().contains(&"3"), "an order not run on the axis: {:?}", s.texts());
        let finite = acc
            .iter()
            .filter(|r| r["response"] == resp)
            .map(|r| ["RS", "RAAE", "RMAE", "NRMSE", "RMSE"].iter().filter(|m| !r[**m].is_empty()).count())
            .sum::<usize>();
        assert_eq!(s.count("circle"), finite + 1, "accuracy_{resp}: markers");
        assert!(s.has_text("accepted level (paper's Table 4)"));
    }

    // Predicted against actual: units, the order and its RS/RAAE, training and validation
    // points as distinct markers, as many as the selected fit used.
    for resp in ["f1", "f2"] {
        let s = Svg::read(&plots.join(format!("predicted_{resp}.svg")));
        let sel = acc.iter().find(|r| r["response"] == resp && r["selected"] == "true").expect("a selected order");
        let (nt, nv) = (num(sel, "n_train") as usize, num(sel, "n_validation") as usize);
        assert!(s.has_text(&format!("actual {resp} (Hz)")) && s.has_text(&format!("predicted {resp} (Hz)")));
        assert!(s.has_text(&format!("order {}: RS = ", sel["order"])) && s.has_text("RAAE = "), "{:?}", s.texts());
        assert!(s.has_text(&format!("training points ({nt})")) && s.has_text(&format!("validation points ({nv})")));
        assert!(s.has_text("y = x"));
        assert_eq!(s.count("circle"), nt + 1, "predicted_{resp}: training circles");
        assert_eq!(s.count("polygon"), nv + 1, "predicted_{resp}: validation triangles");
    }

    // Sensitivity: four panels (means, variances, means scaled by sd, eq. (46)) with their
    // normalization said on the axis, every parameter named in each, no paper bars (not the
    // paper's study).
    let s = Svg::read(&plots.join("sensitivity_f1.svg"));
    for axis in
        ["|kappa_j| / max |kappa|", "|sigma_j| / max |sigma|", "|kappa_j sd_j| / max |kappa sd|", "at most sqrt 2"]
    {
        assert!(s.has_text(axis), "sensitivity: no axis {axis}: {:?}", s.texts());
    }
    for p in ["h_ip2", "d_hj", "b_ip2", "l_ip2"] {
        assert_eq!(s.texts().iter().filter(|t| **t == p).count(), 4, "{p} in each panel");
    }
    assert!(!s.has_text("paper"), "paper bars for another study");
    // 12 bars of ours, the legend's box, the background.
    assert!(s.with_attr("rect", "fill", "#0072B2") >= 12, "our bars");
    assert_eq!(s.with_attr("rect", "fill", "#E69F00"), 0);

    // Reliability: the histogram, f_allow, R_p by each method.
    let s = Svg::read(&plots.join("reliability_f1.svg"));
    assert!(s.has_text("f_allow = 40 Hz") && s.has_text("probability density (1/Hz)") && s.has_text("f1 (Hz)"));
    let (_, sens) = csv(&dir.join("sensitivity.csv"));
    let rp = |k: &str| format!("{:.5}", num(&sens[0], k));
    assert!(
        s.has_text(&format!("{} exact", rp("Rp_exact"))) && s.has_text(&format!("{} FOSM", rp("Rp_fosm"))),
        "{:?}",
        s.texts()
    );
    assert!(s.has_text(&format!("{} Monte Carlo", rp("Rp_mc"))), "{:?}", s.texts());
    assert!(s.with_attr("rect", "fill", "#56B4E9") >= 60, "histogram bins");

    // Workspace: 13 x 13 cells, the study's pose marked.
    let s = Svg::read(&plots.join("workspace.svg"));
    assert!(s.has_text("study pose") && s.has_text("alpha (deg)") && s.has_text("beta (deg)") && s.has_text("z = 1 m"));
    assert!(s.count("rect") >= 169 + 100, "cells and colour bar");
}

#[test]
fn figures_of_an_expression_study_have_no_unit_and_no_workspace() {
    let dir = fresh("figures-quadratic");
    ok(&paquad(&["run", "studies/analytic/quadratic.toml", "--out", dir.to_str().unwrap(), "--force", "--quiet"]));
    let plots = dir.join("plots");
    let s = Svg::read(&plots.join("predicted_y.svg"));
    assert!(s.texts().contains(&"actual y") && s.texts().contains(&"predicted y"), "{:?}", s.texts());
    for f in ["accuracy_y.svg", "sensitivity_y.svg", "reliability_y.svg"] {
        Svg::read(&plots.join(f));
    }
    assert!(!plots.join("workspace.svg").exists());
}

#[test]
fn a_large_predicted_figure_draws_at_most_max_markers_per_series_and_says_so() {
    use paquad::io::plots::{predicted_vs_actual, MAX_MARKERS};
    // 12 000 training and 3 000 validation points: the training series is thinned to
    // MAX_MARKERS evenly spaced points, the validation series is drawn whole.
    let training: Vec<(f64, f64)> = (0..12_000).map(|i| (i as f64, i as f64 + 0.5)).collect();
    let validation: Vec<(f64, f64)> = (0..3_000).map(|i| (i as f64 * 4.0, i as f64 * 4.0 - 0.5)).collect();
    let path = fresh("figures-thinned").with_extension("svg");
    predicted_vs_actual(&path, "many points", "y (Hz)", "note", &training, &validation).unwrap();
    let s = Svg::read(&path);
    assert_eq!(s.count("circle"), MAX_MARKERS + 1, "training circles (and the legend's)");
    assert_eq!(s.count("polygon"), 3_000 + 1, "validation triangles (and the legend's)");
    assert!(s.has_text(&format!("training points (12000, {MAX_MARKERS} drawn)")), "{:?}", s.texts());
    assert!(s.has_text("validation points (3000)"));
}
