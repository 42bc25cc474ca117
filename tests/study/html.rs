//! `report.html`: one self-contained page beside report.md (tables, every figure inlined, the
//! study file, the provenance), with nothing that reaches outside it, and the page loaded for
//! real in headless Chromium (`tests/study/report_browser.py`: no console error, no broken
//! image, no request outside the page, a screenshot of its top that is not blank, kept as
//! `target/test-artifacts/report-top.png`).

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::common::{copy_dir, fresh, ok, paquad, root};

fn run(study: &str, out: &Path) {
    ok(&paquad(&["run", study, "--out", out.to_str().unwrap(), "--force", "--quiet"]));
}

/// Every `src=` and `href=` value in the tags of the page (not in its text, where `<` is
/// escaped).
fn urls(html: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = html;
    while let Some(i) = rest.find('<') {
        rest = &rest[i + 1..];
        let tag = &rest[..rest.find('>').unwrap_or(rest.len())];
        for key in [" src=\"", " href=\""] {
            if let Some(j) = tag.find(key) {
                let v = &tag[j + key.len()..];
                out.push(v[..v.find('"').unwrap_or(v.len())].to_string());
            }
        }
    }
    out
}

fn check_self_contained(dir: &Path) -> String {
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    let svgs: Vec<String> = std::fs::read_dir(dir.join("plots"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n.ends_with(".svg"))
        .collect();
    assert!(!svgs.is_empty());
    for n in &svgs {
        assert!(html.contains(&format!("<code>plots/{n}</code>")), "{n} not in the page");
    }
    for u in urls(&html) {
        assert!(u.starts_with("data:image/svg+xml;base64,") || u.starts_with('#'), "a URL outside the page: {u:.80}");
    }
    assert_eq!(html.matches("data:image/svg+xml;base64,").count(), svgs.len());
    assert!(!html.contains("<script") && !html.contains("<link") && !html.contains("@import"));
    // report.md's tables, the study file, the provenance with the manifest's hashes.
    assert!(html.contains("<table>") && html.contains("Accuracy of the response surfaces (Table 4)"));
    let study = std::fs::read_to_string(dir.join("study.toml")).unwrap();
    let first = study.lines().find(|l| l.starts_with("name =")).unwrap();
    assert!(html.contains(&first.replace('"', "&quot;")), "study file not in the page");
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    let (a, b) = (html.find("<!-- provenance -->").unwrap(), html.find("<!-- /provenance -->").unwrap());
    let prov = &html[a..b];
    for k in ["study_sha256", "paquad_version"] {
        assert!(prov.contains(manifest[k].as_str().unwrap()), "{k} not in the provenance");
    }
    assert!(prov.contains("<td>seed</td>") && prov.contains(&format!("<td>{}</td>", manifest["seed"])), "seed");
    html
}

#[test]
fn report_html_is_one_page_with_every_figure_the_tables_the_study_file_and_the_provenance() {
    let dir = fresh("html-smoke");
    run("studies/smoke.toml", &dir);
    check_self_contained(&dir);
}

#[test]
fn text_from_the_study_file_cannot_reach_outside_the_page() {
    let text = std::fs::read_to_string(root().join("studies/analytic/quadratic.toml")).unwrap();
    let line = text.lines().find(|l| l.starts_with("description =")).unwrap().to_string();
    let hostile = "description = '''<script>alert(1)</script> <img src=\"https://example.com/x.png\"> \
                   ![remote](https://example.com/y.png) [a link](http://example.com) <b>bold</b>'''";
    let study = fresh("html-hostile.toml");
    std::fs::write(&study, text.replace(&line, hostile)).unwrap();
    let dir = fresh("html-hostile");
    run(study.to_str().unwrap(), &dir);
    let html = check_self_contained(&dir);
    assert!(html.contains("&lt;script&gt;alert(1)&lt;/script&gt;") && html.contains("&lt;b&gt;bold&lt;/b&gt;"));
    assert!(html.contains("remote") && html.contains("a link"), "alt and link texts are kept");
}

/// The Chromium binary: `$PAQUAD_CHROMIUM`, or the first of chromium, chromium-browser,
/// google-chrome on the PATH.
fn chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("PAQUAD_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    ["chromium", "chromium-browser", "google-chrome"]
        .iter()
        .flat_map(|name| std::env::split_paths(&path).map(move |d| d.join(name)))
        .find(|p| p.is_file())
}

#[test]
fn the_paper_report_loads_in_headless_chromium_without_errors() {
    let Some(browser) = chromium() else {
        // In CI (CI=true) the browser is installed by .ci/run: its absence is a failure there.
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "CI=true but no chromium on the PATH (.ci/run installs it)"
        );
        eprintln!("NOTICE: html::the_paper_report_loads_in_headless_chromium_without_errors SKIPPED: no chromium (apt-get install chromium)");
        return;
    };
    // The paper's study, analyzed again from the committed records into a scratch directory
    // (no evaluation; results/paper is not touched): all its figures and the paper's columns.
    let src = fresh("html-paper-src");
    std::fs::create_dir_all(&src).unwrap();
    for f in ["manifest.json", "study.toml"] {
        std::fs::copy(root().join("results/paper").join(f), src.join(f)).unwrap();
    }
    copy_dir(&root().join("results/paper/records"), &src.join("records"));
    let out = fresh("html-paper");
    ok(&paquad(&["analyze", src.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]));
    let html = check_self_contained(&out);
    assert!(html.contains("Paper: first natural frequency at pose I.") && html.contains("<th>paper</th>"));
    let fig9 = std::fs::read_to_string(out.join("plots/sensitivity_f1.svg")).unwrap();
    assert!(fig9.contains("paper (Table 5"), "the paper's bars beside ours");
    let acc = |r: &str| std::fs::read_to_string(out.join(format!("plots/accuracy_{r}.svg"))).unwrap();
    assert!(acc("f1").contains("paper (Table 4)") && !acc("f2").contains("paper (Table 4)"), "Table 4 is of f1");
    let target = std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| root().join("target"));
    let shot = target.join("test-artifacts/report-top.png");
    let _ = std::fs::remove_file(&shot);
    let o = Command::new("python3")
        .arg(root().join("tests/study/report_browser.py"))
        .arg(&browser)
        .arg(out.join("report.html"))
        .arg(&shot)
        .output()
        .expect("python3 runs");
    let summary = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}\n{summary}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_str(summary.trim()).unwrap();
    let figures = std::fs::read_dir(out.join("plots")).unwrap().count() as u64;
    assert_eq!(v["images"].as_u64(), Some(figures), "{summary}");
    assert!(v["tables"].as_u64().unwrap() >= 3, "{summary}");
    assert!(std::fs::metadata(&shot).unwrap().len() > 1000, "the screenshot is kept at {}", shot.display());
}
