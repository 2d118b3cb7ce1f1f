//! The report as a document of blocks (headings, paragraphs, tables, figures) that
//! [`super::markdown`] and [`super::html`] render, and [`Grid`], a table of numbers that renders
//! either alone or against a baseline's (value, baseline and delta = value - baseline columns).

/// A figure placed in the document: its file under the report folder and its PNG.
#[derive(Debug, Clone)]
pub struct Image {
    /// Path relative to the report folder (`figures/x.png`).
    pub file: String,
    pub caption: String,
    pub png: Vec<u8>,
    pub width: u32,
    pub height: u32,
}

/// A part of the document.
#[derive(Debug, Clone)]
pub enum Block {
    Heading(u8, String),
    Text(String),
    Table(Table),
    Image(Image),
}

/// A table of text cells.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

/// A number and how to write it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Cell {
    /// A value with this many decimals (NaN: no value).
    Num(f64, usize),
    /// `k/N` (its value for deltas is k).
    Frac(usize, usize),
}

impl Cell {
    pub fn value(self) -> f64 {
        match self {
            Cell::Num(v, _) => v,
            Cell::Frac(k, _) => k as f64,
        }
    }

    fn decimals(self) -> usize {
        match self {
            Cell::Num(_, d) => d,
            Cell::Frac(..) => 0,
        }
    }

    pub fn text(self) -> String {
        match self {
            Cell::Num(v, _) if !v.is_finite() => "—".into(),
            Cell::Num(v, d) => format!("{v:.d$}"),
            Cell::Frac(k, n) => format!("{k}/{n}"),
        }
    }

    /// `self - baseline`, signed, with the decimals of `self`.
    pub fn delta(self, baseline: Cell) -> String {
        let d = self.value() - baseline.value();
        if d.is_finite() {
            let places = self.decimals();
            format!("{d:+.places$}")
        } else {
            "—".into()
        }
    }
}

/// Rows of named numeric columns, keyed by the row's name.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// Header of the key columns (`["Tier"]`, `["Tier", "Mode"]`).
    pub keys: Vec<String>,
    pub columns: Vec<String>,
    pub rows: Vec<(Vec<String>, Vec<Cell>)>,
}

impl Grid {
    /// The grid as a table.
    pub fn table(&self) -> Table {
        Table {
            header: self.keys.iter().chain(&self.columns).cloned().collect(),
            rows: self
                .rows
                .iter()
                .map(|(k, cells)| {
                    k.iter()
                        .cloned()
                        .chain(cells.iter().map(|c| c.text()))
                        .collect()
                })
                .collect(),
        }
    }

    /// The grid against `baseline`'s: one row per key and column with the value, the
    /// baseline's and the delta; rows on one side only show "—" on the other.
    pub fn compare(&self, baseline: &Grid) -> Table {
        let mut keys: Vec<&Vec<String>> = self.rows.iter().map(|(k, _)| k).collect();
        for (k, _) in &baseline.rows {
            if !keys.contains(&k) {
                keys.push(k);
            }
        }
        let mut rows = Vec::new();
        for key in keys {
            let ours = self.cells(key);
            let theirs = baseline.cells(key);
            for (i, column) in self.columns.iter().enumerate() {
                let a = ours.and_then(|c| c.get(i).copied());
                let b = theirs.and_then(|c| c.get(i).copied());
                let text = |c: Option<Cell>| c.map_or("—".into(), Cell::text);
                let delta = match (a, b) {
                    (Some(a), Some(b)) => a.delta(b),
                    _ => "—".into(),
                };
                let mut row = key.clone();
                row.extend([column.clone(), text(a), text(b), delta]);
                rows.push(row);
            }
        }
        let mut header = self.keys.clone();
        header.extend(["Column", "Value", "Baseline", "Delta"].map(String::from));
        Table { header, rows }
    }

    fn cells(&self, key: &[String]) -> Option<&Vec<Cell>> {
        self.rows.iter().find(|(k, _)| k == key).map(|(_, c)| c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(v: f64) -> Grid {
        Grid {
            keys: vec!["Tier".into()],
            columns: vec!["rate".into(), "ok".into()],
            rows: vec![(
                vec!["tier 1".into()],
                vec![Cell::Num(v, 2), Cell::Frac(3, 4)],
            )],
        }
    }

    #[test]
    fn the_delta_is_value_minus_baseline() {
        let t = grid(0.9).compare(&grid(0.7));
        assert_eq!(t.header, ["Tier", "Column", "Value", "Baseline", "Delta"]);
        assert_eq!(t.rows[0], ["tier 1", "rate", "0.90", "0.70", "+0.20"]);
        assert_eq!(t.rows[1], ["tier 1", "ok", "3/4", "3/4", "+0"]);
    }

    #[test]
    fn a_row_on_one_side_only_has_no_delta() {
        let mut other = grid(0.5);
        other.rows[0].0 = vec!["tier 2".into()];
        let t = grid(0.9).compare(&other);
        assert_eq!(t.rows.len(), 4);
        assert_eq!(t.rows[2], ["tier 2", "rate", "—", "0.50", "—"]);
    }
}
