//! Mode tracking in the analysis (issue #12, section 1): for a study whose model tracks modes
//! ([`crate::models::tracking`]), how often each sorted response swapped order with a
//! neighbour over the design (from each sample's tracked assignment) and the smallest gap, the
//! samples whose assignment MAC is below the threshold, and the reliability of "every tracked
//! mode above f_allow" as a series system on the tracked surfaces ([`crate::doe::series`]).
//! Pure computation on the records and the fitted surfaces, plus the report section and the
//! tables `tracking.csv` and `series_reliability.csv`.

use std::fmt::Write;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::doe::series::{first_order_bounds, series_monte_carlo, SeriesMonteCarlo};
use crate::doe::{reliability, stream_seed, DesignSpace, ResponseSurface};
use crate::io::tables::Table;
use crate::models::tracking::{ModalResponse, PoseReference, TrackingPlan};

use super::analysis::{input_moments, FitSummary, MONTE_CARLO_STREAM};
use super::config::StudyConfig;
use super::records::RecordTable;
use super::warnings::Warning;

/// How a sorted response behaved over the design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SortedSummary {
    /// The response (`f1`, `f2@2`, ...).
    pub response: String,
    /// Its pose (0-based).
    pub pose: usize,
    /// k of f_k.
    pub k: usize,
    /// Samples with a tracking record.
    pub samples: usize,
    /// Samples where f_k and f_(k-1) are in the other order than at the reference.
    pub swaps_below: usize,
    /// Samples where f_k and f_(k+1) are in the other order than at the reference.
    pub swaps_above: usize,
    /// Samples where f_k is not the sample's mode paired with reference mode k.
    pub other_mode: usize,
    /// Smallest f_k - f_(k-1) over the design, Hz (None for k = 1).
    pub min_gap_below: Option<f64>,
    /// Smallest f_(k+1) - f_k over the design, Hz (None for the highest mode computed).
    pub min_gap_above: Option<f64>,
    /// Swapped with a neighbour in at least one sample: the sorted surface has a kink inside
    /// the design.
    pub kinked: bool,
}

/// One component of the series system.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeriesComponent {
    /// The tracked response.
    pub response: String,
    /// Order of its surface (the selected one).
    pub order: u8,
    /// beta_i of its surface by the study's moment method.
    pub beta: f64,
    /// P_fi = 1 - Phi(beta_i).
    pub pf_moment: f64,
    /// P_fi by the Monte Carlo on its surface.
    pub pf_mc: Option<f64>,
}

/// Reliability of "every tracked mode above f_allow" as a series system.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeriesSummary {
    /// f_allow (Hz).
    pub allowable: f64,
    /// The pose (0-based).
    pub pose: usize,
    /// Moment method of the components' beta.
    pub method: String,
    /// The components.
    pub components: Vec<SeriesComponent>,
    /// First-order bounds on P_f from the moment-method P_fi.
    pub bounds_moment: (f64, f64),
    /// Monte Carlo on the surfaces (absent when `[reliability] monte_carlo = 0`).
    pub monte_carlo: Option<SeriesMonteCarlo>,
    /// First-order bounds on P_f from the Monte Carlo P_fi.
    pub bounds_mc: Option<(f64, f64)>,
}

/// What the analysis found about the tracking.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrackingSummary {
    /// Modes computed per pose.
    pub modes: usize,
    /// Relative gap of a cluster.
    pub cluster_gap: f64,
    /// MAC threshold.
    pub min_mac: f64,
    /// The reference per pose.
    pub poses: Vec<PoseReference>,
    /// What each tracked response follows: (response, pose, reference modes 1-based).
    pub followed: Vec<(String, usize, Vec<usize>)>,
    /// The sorted responses.
    pub sorted: Vec<SortedSummary>,
    /// Lowest assignment MAC over the tracked modes, per sample with a record (design order).
    pub lowest_mac: Vec<(usize, f64)>,
    /// Samples whose lowest MAC is below `min_mac`: (index, MAC).
    pub flagged: Vec<(usize, f64)>,
    /// The series system (with a `[reliability]` section on a modal response).
    pub series: Option<SeriesSummary>,
}

fn min_opt(a: Option<f64>, b: f64) -> Option<f64> {
    Some(a.map_or(b, |a| a.min(b)))
}

fn sorted_summary(name: &str, pose: usize, k: usize, records: &RecordTable) -> SortedSummary {
    let mut s = SortedSummary {
        response: name.to_string(),
        pose,
        k,
        samples: 0,
        swaps_below: 0,
        swaps_above: 0,
        other_mode: 0,
        min_gap_below: None,
        min_gap_above: None,
        kinked: false,
    };
    for r in (0..records.len()).filter(|&i| records.is_ok(i)) {
        let Some(p) = records.tracking(r).and_then(|t| t.poses.get(pose)) else { continue };
        let i = k - 1;
        if i >= p.f.len() {
            continue;
        }
        s.samples += 1;
        s.other_mode += (p.order[i] != i) as usize;
        if i > 0 {
            s.swaps_below += (p.order[i - 1] > p.order[i]) as usize;
            s.min_gap_below = min_opt(s.min_gap_below, p.f[i] - p.f[i - 1]);
        }
        if i + 1 < p.f.len() {
            s.swaps_above += (p.order[i] > p.order[i + 1]) as usize;
            s.min_gap_above = min_opt(s.min_gap_above, p.f[i + 1] - p.f[i]);
        }
    }
    s.kinked = s.swaps_below + s.swaps_above > 0;
    s
}

/// The tracking summary of a study (None when its model tracks no modes). `warnings` gets the
/// kinked sorted responses and the flagged samples; `notes` what could not be computed.
#[allow(clippy::too_many_arguments)]
pub fn summarize(
    cfg: &StudyConfig,
    space: &DesignSpace,
    records: &RecordTable,
    fits: &[FitSummary],
    surfaces: &[Option<ResponseSurface>],
    selected: &[(String, Option<u8>)],
    notes: &mut Vec<String>,
    warnings: &mut Vec<Warning>,
) -> Result<Option<TrackingSummary>, String> {
    let plan: TrackingPlan = match cfg.model.tracking(&cfg.nominal_parameters()) {
        Ok(Some(p)) => p,
        Ok(None) => return Ok(None),
        Err(crate::models::ModelConfigError::Field { key, message, .. }) => {
            return Err(format!("mode tracking: [model] {key}: {message}"))
        }
        Err(crate::models::ModelConfigError::Toml(e)) => return Err(format!("mode tracking: {}", e.message())),
    };
    let mut sorted = Vec::new();
    let mut followed = Vec::new();
    for p in &plan.responses {
        match p.kind {
            ModalResponse::Sorted(k) => sorted.push(sorted_summary(&p.name, p.pose, k, records)),
            _ => followed.push((p.name.clone(), p.pose, p.modes.iter().map(|i| i + 1).collect())),
        }
    }
    for s in sorted.iter().filter(|s| s.kinked) {
        warnings.push(Warning::Kinked {
            response: s.response.clone(),
            swaps: s.swaps_below + s.swaps_above,
            samples: s.samples,
            min_gap: s.min_gap_below.into_iter().chain(s.min_gap_above).fold(f64::INFINITY, f64::min),
        });
    }
    let mut lowest_mac = Vec::new();
    for r in (0..records.len()).filter(|&i| records.is_ok(i)) {
        let Some(t) = records.tracking(r) else { continue };
        let mut low = f64::INFINITY;
        for (p, rec) in t.poses.iter().enumerate() {
            for &i in plan.poses.get(p).map(|r| r.tracked.as_slice()).unwrap_or(&[]) {
                low = low.min(rec.mac.get(i).copied().unwrap_or(0.0));
            }
        }
        if low.is_finite() {
            lowest_mac.push((r, low));
        }
    }
    let flagged: Vec<(usize, f64)> = lowest_mac.iter().copied().filter(|(_, m)| *m < plan.spec.min_mac).collect();
    if !flagged.is_empty() {
        warnings.push(Warning::LowMac { threshold: plan.spec.min_mac, samples: flagged.clone() });
    }
    let series = series(cfg, space, &plan, fits, surfaces, selected, notes);
    Ok(Some(TrackingSummary {
        modes: plan.spec.modes,
        cluster_gap: plan.spec.cluster_gap,
        min_mac: plan.spec.min_mac,
        poses: plan.poses.clone(),
        followed,
        sorted,
        lowest_mac,
        flagged,
        series,
    }))
}

/// The series system of the tracked single modes at the reliability response's pose.
fn series(
    cfg: &StudyConfig,
    space: &DesignSpace,
    plan: &TrackingPlan,
    fits: &[FitSummary],
    surfaces: &[Option<ResponseSurface>],
    selected: &[(String, Option<u8>)],
    notes: &mut Vec<String>,
) -> Option<SeriesSummary> {
    let rel = cfg.reliability.as_ref()?;
    let pose = plan.responses.get(rel.response_index)?.pose;
    let mut seen = Vec::new();
    let mut comps: Vec<(String, u8, &ResponseSurface)> = Vec::new();
    for p in plan.responses.iter().filter(|p| p.pose == pose) {
        if !matches!(p.kind, ModalResponse::Mode(_) | ModalResponse::Family(..)) || seen.contains(&p.modes[0]) {
            continue;
        }
        seen.push(p.modes[0]);
        match super::analysis::selected_surface(&p.name, selected, fits, surfaces) {
            Some((order, s)) => comps.push((p.name.clone(), order, s)),
            None => {
                notes.push(format!("series system: no surface of {}; not computed", p.name));
                return None;
            }
        }
    }
    if comps.is_empty() {
        return None;
    }
    let moments = input_moments(cfg, space);
    let mut components = Vec::new();
    for (name, order, s) in &comps {
        match reliability(s, space, rel.allowable, &moments, rel.method) {
            Ok(r) => components.push(SeriesComponent {
                response: name.clone(),
                order: *order,
                beta: r.beta,
                pf_moment: 1.0 - r.rp,
                pf_mc: None,
            }),
            Err(e) => {
                notes.push(format!("series system: {name}: {e}; not computed"));
                return None;
            }
        }
    }
    let pfm: Vec<f64> = components.iter().map(|c| c.pf_moment).collect();
    let surfs: Vec<&ResponseSurface> = comps.iter().map(|c| c.2).collect();
    let mc = (rel.monte_carlo > 0)
        .then(|| {
            series_monte_carlo(
                &surfs,
                space,
                rel.allowable,
                &moments,
                rel.monte_carlo,
                stream_seed(cfg.seed, MONTE_CARLO_STREAM),
            )
            .ok()
        })
        .flatten();
    if let Some(m) = &mc {
        for (c, p) in components.iter_mut().zip(&m.component_pf) {
            c.pf_mc = Some(*p);
        }
    }
    Some(SeriesSummary {
        allowable: rel.allowable,
        pose,
        method: rel.method.name().into(),
        bounds_moment: first_order_bounds(&pfm),
        bounds_mc: mc.as_ref().map(|m| first_order_bounds(&m.component_pf)),
        monte_carlo: mc,
        components,
    })
}

fn g4(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.4}")
    } else {
        "-".into()
    }
}

fn p5(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.5}")
    } else {
        "-".into()
    }
}

/// The report's mode-tracking and series-system sections (empty for a study that tracks no
/// modes).
pub fn report_section(a: &super::analysis::Analysis) -> String {
    let Some(t) = &a.tracking else { return String::new() };
    let mut s = String::new();
    let rs = |resp: &str| {
        let sel = a.selected.iter().find(|(r, _)| r == resp).and_then(|(_, o)| *o);
        let f = a.fits.iter().find(|f| f.response == resp && Some(f.order) == sel);
        match (sel, f.and_then(|f| f.accuracy)) {
            (Some(o), Some(acc)) => format!("{o}: RS {:.5}", acc.rs),
            _ => "-".into(),
        }
    };
    let _ = writeln!(
        s,
        "## Modes tracked\n\nAt every sample the lowest {} modes of each pose are paired with the nominal design's by the \
         mass-weighted MAC (in the nominal design's mass matrix) with an optimal one-to-one assignment; consecutive reference \
         modes within a relative gap of {} form a cluster (paired as a subspace); a sample whose assignment MAC is below {} \
         is flagged.\n",
        t.modes, t.cluster_gap, t.min_mac
    );
    for (p, r) in t.poses.iter().enumerate() {
        let _ = writeln!(
            s,
            "Reference modes (pose {}):\n\n| mode | f (Hz) | family | cluster | tracked |\n|---|---|---|---|---|",
            p + 1
        );
        for (i, f) in r.frequencies_hz.iter().enumerate() {
            let cl = r.clusters.iter().position(|c| c.contains(&i)).map(|c| format!("cluster{}", c + 1));
            let _ = writeln!(
                s,
                "| {} | {f:.4} | {} | {} | {} |",
                i + 1,
                if r.families[i].is_empty() { "-" } else { &r.families[i] },
                cl.unwrap_or_else(|| "-".into()),
                if r.tracked.contains(&i) { "yes" } else { "" }
            );
        }
        let _ = writeln!(s);
    }
    let _ = writeln!(
        s,
        "A single mode inside a cluster is paired with one of the cluster's sample modes by its own MAC: its identity is \
         only as well defined as the cluster's modes are apart; the cluster's mean is defined either way.\n\n\
         | tracked response | follows reference mode(s) | selected order: RS |\n|---|---|---|"
    );
    for (name, pose, modes) in &t.followed {
        let m: Vec<String> = modes.iter().map(|m| m.to_string()).collect();
        // a single mode inside a cluster: its identity is only as sharp as the cluster's gap
        let within = match (modes.as_slice(), t.poses.get(*pose)) {
            ([one], Some(r)) => r
                .clusters
                .iter()
                .position(|c| c.contains(&(one - 1)))
                .map(|c| format!(" (in cluster{})", c + 1))
                .unwrap_or_default(),
            _ => String::new(),
        };
        let _ = writeln!(s, "| {name} | {}{within} | {} |", m.join(", "), rs(name));
    }
    let _ = writeln!(
        s,
        "\nSorted responses: in how many samples each swapped order with a neighbouring mode (the pair's tracked \
         identities in the other order than at the reference), and the smallest gap to each neighbour over the design.\n\n\
         | sorted response | samples | swapped with lower | swapped with upper | not reference mode k | smallest gap below (Hz) | smallest gap above (Hz) | selected order: RS |\n\
         |---|---|---|---|---|---|---|---|"
    );
    for x in &t.sorted {
        let _ = writeln!(
            s,
            "| {}{} | {} | {} | {} | {} | {} | {} | {} |",
            x.response,
            if x.kinked { " (kinked)" } else { "" },
            x.samples,
            x.swaps_below,
            x.swaps_above,
            x.other_mode,
            x.min_gap_below.map(g4).unwrap_or_else(|| "-".into()),
            x.min_gap_above.map(g4).unwrap_or_else(|| "-".into()),
            rs(&x.response)
        );
    }
    let _ = writeln!(s);
    for x in t.sorted.iter().filter(|x| x.kinked) {
        let _ = writeln!(
            s,
            "**Warning: {} is kinked**: it swapped order with a neighbouring mode in {} of {} samples; its surface cannot \
             follow the crossing. Use the tracked responses.\n",
            x.response,
            x.swaps_below + x.swaps_above,
            x.samples
        );
    }
    if let Some((i, m)) = t.lowest_mac.iter().copied().min_by(|a, b| a.1.total_cmp(&b.1)) {
        let _ = writeln!(s, "Lowest assignment MAC over the design: {m:.4} (sample {i}).");
    }
    if t.flagged.is_empty() {
        let _ = writeln!(s, "No sample is below MAC {}.\n", t.min_mac);
    } else {
        let list: Vec<String> = t.flagged.iter().take(50).map(|(i, m)| format!("{i} ({m:.3})")).collect();
        let _ = writeln!(
            s,
            "**Warning: {} sample(s) below MAC {}** (their tracked responses may follow another mode): {}{}\n",
            t.flagged.len(),
            t.min_mac,
            list.join(", "),
            if t.flagged.len() > 50 { ", ..." } else { "" }
        );
    }
    if let Some(se) = &t.series {
        series_section(&mut s, a, se);
    }
    s
}

fn series_section(s: &mut String, a: &super::analysis::Analysis, se: &SeriesSummary) {
    let _ = writeln!(
        s,
        "## Series system: every tracked mode above f_allow\n\nThe system fails when some tracked mode is at or below \
         f_allow = {} Hz: g_i(x) = f_i(x) - f_allow on each tracked mode's selected surface (pose {}). P_f by Monte Carlo \
         on the surfaces (the study's input moments and seed, the samples of the sorted check below), and the first-order \
         bounds max_i P_fi <= P_f <= sum_i P_fi.\n",
        se.allowable,
        se.pose + 1
    );
    let _ = writeln!(s, "| estimate | P_f | reliability 1 - P_f |\n|---|---|---|");
    if let Some(m) = &se.monte_carlo {
        let _ = writeln!(
            s,
            "| series system, Monte Carlo on the tracked surfaces ({} samples) | {} (95 % {} to {}) | {} |",
            m.n,
            p5(m.pf),
            p5(m.pf_low),
            p5(m.pf_high),
            p5(1.0 - m.pf)
        );
    }
    if let Some((lo, hi)) = se.bounds_mc {
        let _ = writeln!(
            s,
            "| first-order bounds, Monte Carlo P_fi | {} to {} | {} to {} |",
            p5(lo),
            p5(hi),
            p5(1.0 - hi),
            p5(1.0 - lo)
        );
    }
    let (lo, hi) = se.bounds_moment;
    let _ = writeln!(
        s,
        "| first-order bounds, P_fi = Phi(-beta_i) ({} moments) | {} to {} | {} to {} |",
        se.method,
        p5(lo),
        p5(hi),
        p5(1.0 - hi),
        p5(1.0 - lo)
    );
    if let Some(sen) = &a.sensitivity {
        let _ = writeln!(
            s,
            "| sorted {} (order {}), exact moments | {} | {} |",
            sen.response,
            sen.order,
            p5(1.0 - sen.exact.rp),
            p5(sen.exact.rp)
        );
        if let Some(mc) = sen.monte_carlo {
            let _ = writeln!(
                s,
                "| sorted {} (order {}), Monte Carlo ({} samples) | {} | {} (95 % {} to {}) |",
                sen.response,
                sen.order,
                mc.n,
                p5(1.0 - mc.rp),
                p5(mc.rp),
                p5(mc.ci_low),
                p5(mc.ci_high)
            );
        }
    }
    let _ = writeln!(
        s,
        "\n| component | order | beta | P_fi ({}) | P_fi (Monte Carlo) |\n|---|---|---|---|---|",
        se.method
    );
    for c in &se.components {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} |",
            c.response,
            c.order,
            g4(c.beta),
            p5(c.pf_moment),
            c.pf_mc.map(p5).unwrap_or_else(|| "-".into())
        );
    }
    let _ = writeln!(s);
}

/// `mac_min` and one `mac_modeK` column per tracked reference mode (`@p` with several poses)
/// for `samples.csv`/`samples.parquet` (no columns when the study tracks no modes).
pub fn with_mac_columns(
    mut t: Table,
    a: &super::analysis::Analysis,
    recs: &RecordTable,
    rows: std::ops::Range<usize>,
) -> Table {
    let Some(tr) = &a.tracking else { return t };
    let several = tr.poses.len() > 1;
    let low: std::collections::BTreeMap<usize, f64> = tr.lowest_mac.iter().copied().collect();
    t = t.opt_f64("mac_min", rows.clone().map(|i| low.get(&i).copied()).collect());
    for (p, pr) in tr.poses.iter().enumerate() {
        for &i in &pr.tracked {
            let name = if several { format!("mac_mode{}@{}", i + 1, p + 1) } else { format!("mac_mode{}", i + 1) };
            let v = rows
                .clone()
                .map(|r| recs.tracking(r).and_then(|t| t.poses.get(p)).and_then(|q| q.mac.get(i).copied()))
                .collect();
            t = t.opt_f64(&name, v);
        }
    }
    t
}

/// `tracking.csv` (the sorted responses' swaps and gaps) and `series_reliability.csv`; both
/// removed when the study tracks no modes.
pub fn write_tables(a: &super::analysis::Analysis, dir: &Path) -> Result<(), String> {
    let tp = dir.join("tracking.csv");
    let sp = dir.join("series_reliability.csv");
    let Some(t) = &a.tracking else {
        for p in [&tp, &sp] {
            if p.exists() {
                std::fs::remove_file(p).map_err(|e| format!("{}: {e}", p.display()))?;
            }
        }
        return Ok(());
    };
    let x = &t.sorted;
    Table::new("tracking")
        .str("response", x.iter().map(|s| s.response.clone()).collect())
        .u64("pose", x.iter().map(|s| s.pose as u64 + 1).collect())
        .u64("k", x.iter().map(|s| s.k as u64).collect())
        .u64("samples", x.iter().map(|s| s.samples as u64).collect())
        .u64("swaps_lower", x.iter().map(|s| s.swaps_below as u64).collect())
        .u64("swaps_upper", x.iter().map(|s| s.swaps_above as u64).collect())
        .u64("not_reference_mode", x.iter().map(|s| s.other_mode as u64).collect())
        .opt_f64("min_gap_lower_hz", x.iter().map(|s| s.min_gap_below).collect())
        .opt_f64("min_gap_upper_hz", x.iter().map(|s| s.min_gap_above).collect())
        .bool("kinked", x.iter().map(|s| s.kinked).collect())
        .write_csv(&tp)
        .map_err(|e| e.to_string())?;
    match &t.series {
        None => {
            if sp.exists() {
                std::fs::remove_file(&sp).map_err(|e| format!("{}: {e}", sp.display()))?;
            }
        }
        Some(se) => {
            let mut item = Vec::new();
            let mut resp = Vec::new();
            let mut order = Vec::new();
            let mut beta = Vec::new();
            let mut pfm = Vec::new();
            let mut pfc = Vec::new();
            let mut lo = Vec::new();
            let mut hi = Vec::new();
            for c in &se.components {
                item.push("component".to_string());
                resp.push(c.response.clone());
                order.push(Some(c.order as u64));
                beta.push(Some(c.beta));
                pfm.push(Some(c.pf_moment));
                pfc.push(c.pf_mc);
                lo.push(None);
                hi.push(None);
            }
            let mut row = |it: &str, m: Option<f64>, c: Option<f64>, l: Option<f64>, h: Option<f64>| {
                item.push(it.to_string());
                resp.push(String::new());
                order.push(None);
                beta.push(None);
                pfm.push(m);
                pfc.push(c);
                lo.push(l);
                hi.push(h);
            };
            if let Some(m) = &se.monte_carlo {
                row("system_monte_carlo", None, Some(m.pf), Some(m.pf_low), Some(m.pf_high));
            }
            row("bounds_moment", None, None, Some(se.bounds_moment.0), Some(se.bounds_moment.1));
            if let Some((l, h)) = se.bounds_mc {
                row("bounds_monte_carlo", None, None, Some(l), Some(h));
            }
            if let Some(sen) = &a.sensitivity {
                row(
                    &format!("sorted_{}", sen.response),
                    Some(1.0 - sen.exact.rp),
                    sen.monte_carlo.map(|m| 1.0 - m.rp),
                    sen.monte_carlo.map(|m| 1.0 - m.ci_high),
                    sen.monte_carlo.map(|m| 1.0 - m.ci_low),
                );
            }
            let n = item.len();
            Table::new("series_reliability")
                .str("item", item)
                .str("response", resp)
                .opt_u64("order", order)
                .opt_f64("beta", beta)
                .opt_f64("pf_moment", pfm)
                .opt_f64("pf_monte_carlo", pfc)
                .opt_f64("pf_low", lo)
                .opt_f64("pf_high", hi)
                .f64("allowable_hz", vec![se.allowable; n])
                .write_csv(&sp)
                .map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}
