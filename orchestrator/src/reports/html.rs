//! A report as one self-contained HTML file (`report --html`, the study's `report.html`): the
//! report's Markdown rendered by pulldown-cmark (CommonMark with tables), every local figure
//! inlined as a base64 `data:` URL, a small style sheet, no script and no external reference.
//! The file can be mailed, attached to a ticket or opened offline in any browser.

use base64::Engine as _;
use pulldown_cmark::{CowStr, Event, Options, Parser, Tag};
use std::path::{Path, PathBuf};

/// Why a report's HTML could not be written; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum HtmlError {
    #[error("{}: the report's figure cannot be read: {source}", path.display())]
    Figure {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Write(#[from] cosim::outfile::WriteError),
}

const STYLE: &str = "body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#1a1a1a;line-height:1.45}\
h1{font-size:1.6em;border-bottom:2px solid #ccc;padding-bottom:.2em}h2{font-size:1.3em;margin-top:1.6em}\
table{border-collapse:collapse;margin:.8em 0;font-size:.9em}th,td{border:1px solid #ccc;padding:.25em .6em;text-align:left;vertical-align:top}\
th{background:#f2f2f2}td{font-variant-numeric:tabular-nums}img{max-width:100%;height:auto;border:1px solid #eee}\
code{background:#f5f5f5;padding:0 .2em}.verdict-ok{color:#0a6b2a;font-weight:600}.verdict-bad{color:#b00020;font-weight:600}";

/// Escapes text for HTML element content and attribute values.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

fn mime(path: &str) -> Option<&'static str> {
    let lower = path.to_ascii_lowercase();
    [
        (".png", "image/png"),
        (".svg", "image/svg+xml"),
        (".jpg", "image/jpeg"),
        (".jpeg", "image/jpeg"),
    ]
    .into_iter()
    .find(|(ext, _)| lower.ends_with(ext))
    .map(|(_, m)| m)
}

/// Renders the Markdown `md` as a whole HTML page titled `title`; images with a relative path
/// are read from `base` and inlined (an image that cannot be read is an error: the page would
/// show a broken figure).
pub fn render(title: &str, md: &str, base: &Path) -> Result<String, HtmlError> {
    let mut events = Vec::new();
    for ev in Parser::new_ext(md, Options::ENABLE_TABLES) {
        let ev = match ev {
            Event::Start(Tag::Image {
                link_type,
                dest_url,
                title,
                id,
            }) if !dest_url.contains("://") && !dest_url.starts_with("data:") => {
                let path = base.join(dest_url.as_ref());
                let bytes =
                    std::fs::read(&path).map_err(|source| HtmlError::Figure { path, source })?;
                let url = format!(
                    "data:{};base64,{}",
                    mime(&dest_url).unwrap_or("application/octet-stream"),
                    base64::engine::general_purpose::STANDARD.encode(bytes)
                );
                Event::Start(Tag::Image {
                    link_type,
                    dest_url: CowStr::from(url),
                    title,
                    id,
                })
            }
            ev => ev,
        };
        events.push(ev);
    }
    let mut body = String::new();
    pulldown_cmark::html::push_html(&mut body, events.into_iter());
    Ok(format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<meta name=\"generator\" content=\"yawdamp orchestrator {}\">\n<title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n{body}</body>\n</html>\n",
        env!("CARGO_PKG_VERSION"),
        escape(title)
    ))
}

/// Writes [`render`]`(title, md, base)` to `path` (through its `.partial`).
pub fn write(path: &Path, title: &str, md: &str, base: &Path) -> Result<(), HtmlError> {
    let page = render(title, md, base)?;
    cosim::outfile::write_atomic(path, page.as_bytes())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn figures_are_inlined_and_text_escaped() {
        let dir = std::env::temp_dir().join(format!("yawdamp-html-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("f.png"), [0x89, b'P', b'N', b'G']).unwrap();
        let page = render(
            "a <b> & c",
            "# Title\n\n| a | b |\n| - | - |\n| 1 | <2> |\n\n![fig](f.png)\n",
            &dir,
        )
        .unwrap();
        assert!(
            page.contains("<title>a &lt;b&gt; &amp; c</title>"),
            "{page}"
        );
        assert!(
            page.contains("src=\"data:image/png;base64,iVBORw==\""),
            "{page}"
        );
        assert!(page.contains("<table>"), "{page}");
        assert!(
            !page.contains("f.png"),
            "no reference to the file is left: {page}"
        );
        let missing = render("t", "![fig](nope.png)", &dir).unwrap_err();
        assert!(missing.to_string().contains("nope.png"), "{missing}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
