//! `report.md`: the document as Markdown, tables as pipe tables, figures linked by file with
//! their caption below.

use super::doc::{Block, Table};

/// The document as Markdown.
pub fn markdown(blocks: &[Block]) -> String {
    let mut md = String::new();
    for block in blocks {
        match block {
            Block::Heading(level, text) => {
                md.push_str(&format!("{} {text}\n\n", "#".repeat(usize::from(*level))));
            }
            Block::Text(text) => md.push_str(&format!("{text}\n\n")),
            Block::Table(table) => md.push_str(&pipe_table(table)),
            Block::Image(image) => {
                let name = image.file.rsplit('/').next().unwrap_or(&image.file);
                md.push_str(&format!(
                    "![{name}]({})\n\n{}\n\n",
                    image.file, image.caption
                ));
            }
        }
    }
    md
}

fn cell(text: &str) -> String {
    text.replace('|', "\\|").replace('\n', " ")
}

fn pipe_table(table: &Table) -> String {
    let row = |cells: &[String]| {
        let cells: Vec<String> = cells.iter().map(|c| cell(c)).collect();
        format!("| {} |\n", cells.join(" | "))
    };
    let mut md = row(&table.header);
    md.push_str(&format!("|{}\n", " --- |".repeat(table.header.len())));
    for r in &table.rows {
        md.push_str(&row(r));
    }
    md.push('\n');
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_table_is_a_pipe_table_with_pipes_escaped() {
        let t = Table {
            header: vec!["a".into(), "b".into()],
            rows: vec![vec!["x|y".into(), "1".into()]],
        };
        assert_eq!(
            pipe_table(&t),
            "| a | b |\n| --- | --- |\n| x\\|y | 1 |\n\n"
        );
    }
}
