//! `report.html`: the document as one self-contained page: its style inline, every image
//! inlined as a `data:image/png;base64,` URI, no external resource of any kind.

use base64::Engine as _;

use super::doc::{Block, Image, Table};

const STYLE: &str = "body{font-family:sans-serif;margin:2em auto;max-width:1300px;color:#222}\
table{border-collapse:collapse;margin:1em 0}th,td{border:1px solid #bbb;padding:3px 8px;\
text-align:right}th{background:#eee}td:first-child,th:first-child{text-align:left}\
figure{margin:1em 0}img{max-width:100%;height:auto;border:1px solid #ddd}\
figcaption{font-size:90%;color:#555}";

/// The document as a self-contained HTML page titled `title`.
pub fn html(title: &str, blocks: &[Block]) -> String {
    let mut page = format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n",
        escape(title)
    );
    for block in blocks {
        page.push_str(&match block {
            Block::Heading(level, text) => format!("<h{level}>{}</h{level}>\n", escape(text)),
            Block::Text(text) => format!("<p>{}</p>\n", escape(text)),
            Block::Table(table) => html_table(table),
            Block::Image(image) => figure(image),
        });
    }
    page.push_str("</body>\n</html>\n");
    page
}

/// Text safe inside an element or an attribute.
pub fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn html_table(table: &Table) -> String {
    let row = |tag: &str, cells: &[String]| {
        let cells: String = cells
            .iter()
            .map(|c| format!("<{tag}>{}</{tag}>", escape(c)))
            .collect();
        format!("<tr>{cells}</tr>\n")
    };
    let body: String = table.rows.iter().map(|r| row("td", r)).collect();
    format!(
        "<table>\n<thead>{}</thead>\n<tbody>\n{body}</tbody>\n</table>\n",
        row("th", &table.header).trim_end()
    )
}

fn figure(image: &Image) -> String {
    let data = base64::engine::general_purpose::STANDARD.encode(&image.png);
    format!(
        "<figure><img src=\"data:image/png;base64,{data}\" width=\"{}\" height=\"{}\" alt=\"{}\"><figcaption>{}</figcaption></figure>\n",
        image.width,
        image.height,
        escape(&image.caption),
        escape(&image.caption)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_image_is_inlined_as_base64() {
        let image = Image {
            file: "figures/a.png".into(),
            caption: "a <b>".into(),
            png: b"abc".to_vec(),
            width: 2,
            height: 1,
        };
        let page = html("t", &[Block::Image(image)]);
        assert!(
            page.contains("src=\"data:image/png;base64,YWJj\""),
            "{page}"
        );
        assert!(page.contains("a &lt;b&gt;"));
        assert!(!page.contains("figures/a.png"));
    }
}
