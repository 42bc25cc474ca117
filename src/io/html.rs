//! A self-contained HTML page from a markdown report and figures: `report.html` of a results
//! directory. Markdown is rendered by `pulldown-cmark` (tables on); every figure is inlined as
//! a `data:` URI; every text embedded is escaped. The page makes no request of any kind: raw
//! HTML in the markdown is shown as text, links keep their text only, an image is inlined when
//! it names one of the page's figures and replaced by its alt text otherwise, and a Content
//! Security Policy forbids everything but inline styles and `data:` images.

use base64::Engine;
use pulldown_cmark::{Event, Options, Parser, Tag, TagEnd};

/// A figure of the page: its file name (`plots/accuracy_f1.svg`) and its SVG bytes.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// File name, relative to the page (what a markdown image names).
    pub name: String,
    /// A caption.
    pub caption: String,
    /// The SVG document.
    pub svg: Vec<u8>,
}

/// What one page holds.
#[derive(Debug, Clone, Default)]
pub struct Page<'a> {
    /// The page title.
    pub title: &'a str,
    /// The report (markdown), rendered first.
    pub report_md: &'a str,
    /// Figures, shown in this order after the report.
    pub figures: &'a [Figure],
    /// Text files shown verbatim (heading, text), e.g. the study file.
    pub files: &'a [(String, String)],
    /// Provenance (markdown), shown between `<!-- provenance -->` and `<!-- /provenance -->`
    /// with `provenance_json` below it.
    pub provenance_md: &'a str,
    /// A JSON document shown verbatim in the provenance section (the manifest).
    pub provenance_json: &'a str,
}

/// `s` escaped for HTML text and attribute values.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

/// An `<img>` of an SVG as a `data:` URI.
fn img(svg: &[u8], alt: &str) -> String {
    format!(
        "<img src=\"data:image/svg+xml;base64,{}\" alt=\"{}\">",
        base64::engine::general_purpose::STANDARD.encode(svg),
        escape(alt)
    )
}

/// Markdown (CommonMark with tables) to HTML, with nothing that reaches outside the page: raw
/// HTML becomes text, links lose their targets, and images are inlined from `figures` (by
/// name) or replaced by their alt text.
pub fn markdown_to_html(md: &str, figures: &[Figure]) -> String {
    let mut events = Vec::new();
    let mut image: Option<(String, String)> = None;
    for ev in Parser::new_ext(md, Options::ENABLE_TABLES) {
        if image.is_some() {
            match ev {
                Event::End(TagEnd::Image) => {
                    if let Some((dest, alt)) = image.take() {
                        match figures.iter().find(|f| f.name == dest) {
                            Some(f) => events.push(Event::InlineHtml(img(&f.svg, &alt).into())),
                            None => events.push(Event::Text(alt.into())),
                        }
                    }
                }
                Event::Text(t) | Event::Code(t) => {
                    if let Some((_, alt)) = image.as_mut() {
                        alt.push_str(&t);
                    }
                }
                _ => {}
            }
            continue;
        }
        match ev {
            Event::Html(t) | Event::InlineHtml(t) => events.push(Event::Text(t)),
            Event::Start(Tag::Link { .. }) | Event::End(TagEnd::Link) => {}
            Event::Start(Tag::Image { dest_url, .. }) => image = Some((dest_url.to_string(), String::new())),
            other => events.push(other),
        }
    }
    let mut out = String::new();
    pulldown_cmark::html::push_html(&mut out, events.into_iter());
    out
}

const CSS: &str = "body{font-family:sans-serif;margin:0;color:#111;background:#fff;line-height:1.45}\
main{max-width:1200px;margin:0 auto;padding:1em 2em 4em}\
nav{background:#0072b2;color:#fff;padding:.6em 2em;font-size:.95em}\
nav a{color:#fff;margin-right:1.5em}\
table{border-collapse:collapse;margin:.8em 0;font-size:.9em}\
th,td{border:1px solid #bbb;padding:.25em .6em;text-align:left;vertical-align:top}\
th{background:#eef4f9}\
tr:nth-child(even) td{background:#fafafa}\
pre{background:#f6f6f6;border:1px solid #ddd;padding:.8em;overflow-x:auto;font-size:.85em}\
code{background:#f3f3f3;padding:0 .2em}\
figure{margin:1.5em 0;border-top:1px solid #ddd;padding-top:.8em}\
figure img{max-width:100%;height:auto}\
figcaption{color:#444;font-size:.9em}\
h1{margin-top:.4em}h2{border-bottom:2px solid #0072b2;padding-bottom:.2em;margin-top:2em}";

/// The whole page (deterministic for the same inputs).
pub fn render(page: &Page) -> String {
    let mut h = String::new();
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    // Nothing but this page's own styles and data: images may load.
    h.push_str(
        "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src data:; style-src 'unsafe-inline'\">\n",
    );
    h.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n");
    h.push_str(&format!("<title>{}</title>\n<style>{CSS}</style>\n</head>\n<body>\n", escape(page.title)));
    h.push_str("<nav><a href=\"#report\">Report</a><a href=\"#figures\">Figures</a>");
    if !page.files.is_empty() {
        h.push_str("<a href=\"#files\">Study file</a>");
    }
    h.push_str("<a href=\"#provenance\">Provenance</a></nav>\n<main>\n");
    h.push_str("<section id=\"report\">\n");
    h.push_str(&markdown_to_html(page.report_md, page.figures));
    h.push_str("</section>\n<section id=\"figures\">\n<h2>Figures</h2>\n");
    for (i, f) in page.figures.iter().enumerate() {
        h.push_str(&format!(
            "<figure id=\"figure-{}\">\n{}\n<figcaption>Figure {}: {} (<code>{}</code>)</figcaption>\n</figure>\n",
            i + 1,
            img(&f.svg, &f.caption),
            i + 1,
            escape(&f.caption),
            escape(&f.name)
        ));
    }
    h.push_str("</section>\n");
    if !page.files.is_empty() {
        h.push_str("<section id=\"files\">\n");
        for (title, text) in page.files {
            h.push_str(&format!("<h2>{}</h2>\n<pre>{}</pre>\n", escape(title), escape(text)));
        }
        h.push_str("</section>\n");
    }
    h.push_str("<!-- provenance -->\n<section id=\"provenance\">\n<h2>Provenance</h2>\n");
    h.push_str(&markdown_to_html(page.provenance_md, &[]));
    if !page.provenance_json.is_empty() {
        h.push_str(&format!(
            "<details><summary>manifest.json</summary>\n<pre>{}</pre>\n</details>\n",
            escape(page.provenance_json)
        ));
    }
    h.push_str("</section>\n<!-- /provenance -->\n</main>\n</body>\n</html>\n");
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markdown_reaches_nothing_outside_the_page_and_escapes_text() {
        let md = "# A <b>title</b>\n\n<script>alert(1)</script>\n\n| a | b |\n|---|---|\n| 1 < 2 | [x](https://example.com) |\n\n\
                  ![remote](http://example.com/a.png) ![local](plots/a.svg)\n";
        let figs = [Figure { name: "plots/a.svg".into(), caption: "a".into(), svg: b"<svg/>".to_vec() }];
        let html = markdown_to_html(md, &figs);
        assert!(!html.contains("<script") && html.contains("&lt;script&gt;"), "{html}");
        assert!(!html.contains("<b>"), "{html}");
        assert!(html.contains("<table>") && html.contains("<td>1 &lt; 2</td>"), "{html}");
        assert!(!html.contains("href") && !html.contains("http://example.com/a.png\""), "{html}");
        assert!(html.contains("remote") && html.contains("data:image/svg+xml;base64,PHN2Zy8+"), "{html}");
    }

    #[test]
    fn the_page_escapes_files_and_marks_its_provenance() {
        let files = [("study.toml".to_string(), "description = \"<img src=x onerror=alert(1)>\"".to_string())];
        let page = Page {
            title: "t <x>",
            report_md: "text",
            files: &files,
            provenance_md: "| k | v |\n|---|---|\n| seed | 1 |",
            provenance_json: "{\"a\": \"<b>\"}",
            ..Default::default()
        };
        let h = render(&page);
        assert!(h.contains("&lt;img src=x onerror=alert(1)&gt;") && !h.contains("<img src=x"));
        assert!(h.contains("<title>t &lt;x&gt;</title>"));
        let (a, b) = (h.find("<!-- provenance -->").unwrap(), h.find("<!-- /provenance -->").unwrap());
        assert!(a < b && h[a..b].contains("<td>seed</td>") && h[a..b].contains("&lt;b&gt;"));
    }
}
