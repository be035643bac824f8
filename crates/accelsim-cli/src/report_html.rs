//! The HTML page of `accelsim report`: the library's Markdown
//! ([`accelsim::analysis::selection_page::Report::to_markdown`]) turned into HTML, so the
//! page and report.md say the same, with every figure embedded as a base64 PNG data URI
//! (the page needs no other file). A small script marks, once the page has loaded, how
//! many of its images decoded (`data-images-loaded="k/n"` on `<body>` and in the title).
//!
//! The converter handles the Markdown the report writes: `#` headings, paragraphs,
//! `| … |` tables (header, rule, rows), fenced code blocks, image lines `![alt](file)`
//! and inline `code`, *emphasis* and **strong**; everything else is text, escaped.

use accelsim::analysis::selection_page::Report;

const STYLE: &str = "body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222;line-height:1.45}\
table{border-collapse:collapse;margin:1em 0;font-size:0.92em}th,td{border:1px solid #bbb;padding:0.25em 0.6em;text-align:left;vertical-align:top}\
th{background:#eef}tr:nth-child(even) td{background:#f7f7fa}pre{background:#f4f4f4;padding:0.6em;overflow-x:auto;font-size:0.85em}\
code{background:#f4f4f4;padding:0 0.2em}img{max-width:100%;border:1px solid #ddd;margin:0.5em 0}h2{border-bottom:1px solid #ccc;padding-bottom:0.2em}";

const SCRIPT: &str = "window.addEventListener('load',function(){var im=Array.prototype.slice.call(document.images);\
var ok=im.filter(function(i){return i.complete&&i.naturalWidth>0;}).length;var s=ok+'/'+im.length;\
document.body.setAttribute('data-images-loaded',s);document.title=document.title+' [images '+s+']';});";

/// Standard base64 (RFC 4648 §4, with padding).
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                out.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Inline Markdown: `code`, **strong**, *emphasis*; the rest escaped.
fn inline(s: &str) -> String {
    let mut out = String::new();
    let mut parts = s.split('`');
    let mut code = false;
    for p in parts.by_ref() {
        if code {
            out.push_str(&format!("<code>{}</code>", escape(p)));
        } else {
            let mut t = escape(p);
            for (mark, tag) in [("**", "strong"), ("*", "em")] {
                let pieces: Vec<&str> = t.split(mark).collect();
                if pieces.len() >= 3 && pieces.len() % 2 == 1 {
                    t = pieces
                        .iter()
                        .enumerate()
                        .map(|(i, x)| {
                            if i % 2 == 1 {
                                format!("<{tag}>{x}</{tag}>")
                            } else {
                                x.to_string()
                            }
                        })
                        .collect();
                }
            }
            out.push_str(&t);
        }
        code = !code;
    }
    out
}

fn slug(s: &str) -> String {
    let s: String = s
        .chars()
        .map(|c| {
            if c.is_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '-'
            }
        })
        .collect();
    s.split('-')
        .filter(|x| !x.is_empty())
        .collect::<Vec<_>>()
        .join("-")
}

fn cells(line: &str) -> Vec<String> {
    let t = line.trim().trim_start_matches('|').trim_end_matches('|');
    // `\|` is a literal bar inside a cell.
    t.replace("\\|", "\u{0}")
        .split('|')
        .map(|c| c.trim().replace('\u{0}', "|"))
        .collect()
}

/// The page: the Markdown `md` as HTML, images looked up by file name in `figures`.
pub fn page(report: &Report, md: &str, figures: &[(String, Vec<u8>)]) -> String {
    let mut body = String::new();
    let mut lines = md.lines().peekable();
    let mut heading = String::new();
    let mut para: Vec<String> = Vec::new();
    let flush = |para: &mut Vec<String>, body: &mut String| {
        if !para.is_empty() {
            body.push_str(&format!("<p>{}</p>\n", inline(&para.join(" "))));
            para.clear();
        }
    };
    while let Some(line) = lines.next() {
        let t = line.trim_end();
        if let Some(h) = t.strip_prefix('#') {
            flush(&mut para, &mut body);
            let level = 1 + h.chars().take_while(|c| *c == '#').count();
            let text = h.trim_start_matches('#').trim();
            heading = slug(text);
            body.push_str(&format!(
                "<h{level} id=\"{heading}\">{}</h{level}>\n",
                inline(text)
            ));
        } else if t.starts_with("```") {
            flush(&mut para, &mut body);
            let mut code = String::new();
            for l in lines.by_ref() {
                if l.starts_with("```") {
                    break;
                }
                code.push_str(l);
                code.push('\n');
            }
            body.push_str(&format!("<pre><code>{}</code></pre>\n", escape(&code)));
        } else if t.starts_with('|') {
            flush(&mut para, &mut body);
            let head = cells(t);
            lines.next(); // the |---| rule
            body.push_str(&format!("<table id=\"table-{heading}\">\n<thead><tr>"));
            for c in &head {
                body.push_str(&format!("<th>{}</th>", inline(c)));
            }
            body.push_str("</tr></thead>\n<tbody>\n");
            while let Some(row) = lines.next_if(|l| l.starts_with('|')) {
                body.push_str("<tr>");
                for c in cells(row) {
                    body.push_str(&format!("<td>{}</td>", inline(&c)));
                }
                body.push_str("</tr>\n");
            }
            body.push_str("</tbody></table>\n");
        } else if let Some(img) = t.strip_prefix("![").and_then(|r| r.strip_suffix(')')) {
            flush(&mut para, &mut body);
            let (alt, file) = img.split_once("](").unwrap_or((img, ""));
            let src = figures
                .iter()
                .find(|f| f.0 == file)
                .map_or(file.to_string(), |f| {
                    format!("data:image/png;base64,{}", base64(&f.1))
                });
            body.push_str(&format!(
                "<figure><img src=\"{src}\" alt=\"{}\"><figcaption>{}</figcaption></figure>\n",
                escape(alt),
                escape(alt)
            ));
        } else if t.is_empty() {
            flush(&mut para, &mut body);
        } else {
            para.push(t.to_string());
        }
    }
    flush(&mut para, &mut body);
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>{STYLE}</style>\n<script>{SCRIPT}</script>\n</head>\n<body>\n{body}</body>\n</html>\n",
        escape(&report.title)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(i.as_bytes()), o);
        }
    }

    #[test]
    fn inline_marks_and_escapes() {
        assert_eq!(
            inline("a `x<y` *b* **c** d"),
            "a <code>x&lt;y</code> <em>b</em> <strong>c</strong> d"
        );
        assert_eq!(cells("| a | b\\|c |"), ["a", "b|c"]);
        assert_eq!(slug("2. ADXL355 (100 Hz)"), "2-adxl355-100-hz");
    }
}
