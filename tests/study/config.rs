//! The shipped study files validate, with the sizes the paper's Section 5 implies.

use paquad::study::config::{n_terms, DistributionSpec, MomentsSource, StudyConfig};
use paquad::study::design::StudyDesign;

use crate::common::root;

fn load(rel: &str) -> StudyConfig {
    let p = root().join(rel);
    StudyConfig::load(&p).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn paper_study_is_section_5() {
    let c = load("studies/paper.toml");
    assert_eq!(c.dim(), 20);
    assert_eq!(c.surrogate.orders, vec![1, 2, 3, 4]);
    let sizes: Vec<usize> = c.design.sets.iter().map(|s| s.size).collect();
    assert_eq!(sizes, vec![42, 21, 462, 231, 502, 251, 542, 271]);
    assert_eq!(c.responses, vec!["f1", "f2", "f3", "f4", "f5", "f6"]);
    let r = c.reliability.as_ref().unwrap();
    assert_eq!(r.response, "f1");
    assert_eq!(r.moments, MomentsSource::Reference);
    // +-10 % uniform around the Table 3 means.
    for (p, t) in c.parameters.iter().zip(paquad::mechanism::params::TABLE3.iter()) {
        assert_eq!(p.name, t.name);
        match p.distribution {
            DistributionSpec::Uniform { lower, upper } => {
                assert!((lower - 0.9 * t.mean).abs() < 1e-15 && (upper - 1.1 * t.mean).abs() < 1e-15)
            }
            _ => panic!("{} not uniform", p.name),
        }
    }
}

#[test]
fn term_counts_match_the_basis() {
    for d in [1, 2, 3, 7, 20] {
        for o in 1..=4u8 {
            assert_eq!(n_terms(o, d), paquad::doe::PolynomialBasis::n_terms_for(o, d), "order {o} dim {d}");
        }
    }
}

#[test]
fn every_shipped_study_validates_and_its_design_is_deterministic() {
    let mut files = vec!["studies/paper.toml".to_string(), "studies/smoke.toml".to_string()];
    for e in std::fs::read_dir(root().join("studies/analytic")).unwrap() {
        let p = e.unwrap().path();
        files.push(format!("studies/analytic/{}", p.file_name().unwrap().to_string_lossy()));
    }
    assert!(files.len() >= 6);
    for f in &files {
        let c = load(f);
        if c.n_points() > 5000 {
            continue; // the 100k memory study
        }
        let a = StudyDesign::build(&c).unwrap();
        let b = StudyDesign::build(&c).unwrap();
        assert_eq!(a.len(), c.n_points());
        for (x, y) in a.sets.iter().zip(&b.sets) {
            assert_eq!(x.to_vec(), y.to_vec(), "{f}: {}", x.spec.name);
        }
        // Sets are independent streams: no two sets share a seed.
        let mut seeds: Vec<u64> = a.sets.iter().map(|s| s.seed).collect();
        seeds.sort_unstable();
        seeds.dedup();
        assert_eq!(seeds.len(), a.sets.len(), "{f}");
    }
}

#[test]
fn paper_tracked_is_the_paper_design_with_the_lateral_pair_as_cluster1() {
    let p = load("studies/paper.toml");
    let t = load("studies/paper-tracked.toml");
    assert_eq!((p.seed, &p.design, &p.parameters), (t.seed, &t.design, &t.parameters));
    assert_eq!(&t.responses[..6], &p.responses[..]);
    let (dp, dt) = (StudyDesign::build(&p).unwrap(), StudyDesign::build(&t).unwrap());
    for i in 0..dp.len() {
        assert_eq!(dp.point(i).unwrap().1, dt.point(i).unwrap().1);
    }
    // The nominal design's two lowest modes are its lateral pair, 0.3 % apart: cluster 1.
    let plan = t.model.tracking(&t.nominal_parameters()).unwrap().unwrap();
    let r = &plan.poses[0];
    assert_eq!(r.clusters[0], vec![0, 1]);
    assert_eq!((r.families[0].as_str(), r.families[1].as_str()), ("lateral", "lateral"));
    let lateral2 = plan.responses.iter().find(|x| x.name == "lateral2").unwrap();
    assert_eq!(lateral2.modes, vec![1]);
    assert_eq!(p.model.tracking(&p.nominal_parameters()).unwrap(), None);
}

/// A design held in scratch files (`study::store::Spill`) is the design held in memory, bit for
/// bit, for the plain and the optimized samplers (the optimized ones hand their columns over
/// after optimizing; plain LHS is drawn column by column straight into the file).
#[test]
fn a_spilled_design_holds_the_bits_of_the_design_in_memory() {
    use paquad::study::store::Spill;
    let bits = |v: Vec<f64>| v.into_iter().map(f64::to_bits).collect::<Vec<_>>();
    let mut files = vec!["studies/paper.toml".to_string()];
    for e in std::fs::read_dir(root().join("studies/analytic")).unwrap() {
        let p = e.unwrap().path();
        files.push(format!("studies/analytic/{}", p.file_name().unwrap().to_string_lossy()));
    }
    let mut samplers = std::collections::BTreeSet::new();
    for f in &files {
        let c = load(f);
        samplers.insert(format!("{:?}", c.design.sampler));
        let (mem, file) = (
            StudyDesign::build_with(&c, Spill::never()).unwrap(),
            StudyDesign::build_with(&c, Spill::above(0)).unwrap(),
        );
        assert_eq!(mem.len(), file.len());
        for (x, y) in mem.sets.iter().zip(&file.sets) {
            assert!(!x.points.is_spilled());
            assert_eq!(y.points.is_spilled(), cfg!(unix), "{f}: {}", y.spec.name);
            assert_eq!(bits(x.to_vec()), bits(y.to_vec()), "{f}: {}", x.spec.name);
            assert_eq!(x.criterion, y.criterion);
        }
        // Point by point and across sets, too.
        let d = mem.space.dim();
        let (mut a, mut b) = (vec![0.0; 7 * d], vec![0.0; 7 * d]);
        let start = mem.sets[0].spec.size.saturating_sub(3);
        if start + 7 <= mem.len() {
            mem.read_points(start, &mut a);
            file.read_points(start, &mut b);
            assert_eq!(bits(a), bits(b));
        }
        assert_eq!(bits(mem.point(mem.len() - 1).unwrap().1), bits(file.point(file.len() - 1).unwrap().1));
    }
    assert!(samplers.len() >= 2, "plain and optimized samplers among the shipped studies: {samplers:?}");
}
