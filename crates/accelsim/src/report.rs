//! Renderers shared by the analysis results: a [`Table`] of already-formatted cells,
//! written as aligned text, Markdown or CSV (RFC 4180 quoting). Results themselves are
//! `serde`-serialisable values; JSON is `serde_json` of the result.

use serde::Serialize;

/// Output format of a result.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// The human-readable report.
    Text,
    /// Markdown tables.
    Markdown,
    /// Comma-separated values.
    Csv,
    /// JSON (`serde_json` of the result value).
    Json,
}

/// A table: column names and rows of formatted cells.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Table {
    /// Column names.
    pub columns: Vec<String>,
    /// Rows, each as long as `columns`.
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// A table from column names and rows.
    pub fn new(columns: &[&str], rows: Vec<Vec<String>>) -> Table {
        Table {
            columns: columns.iter().map(|c| c.to_string()).collect(),
            rows,
        }
    }

    /// The header and the rows as plain text, each column right-aligned to its widest cell
    /// (width in characters), columns two spaces apart, one line per row.
    pub fn to_aligned_text(&self) -> String {
        let widths: Vec<usize> = (0..self.columns.len())
            .map(|c| {
                self.rows
                    .iter()
                    .filter_map(|l| l.get(c))
                    .chain([&self.columns[c]])
                    .map(|x| x.chars().count())
                    .max()
                    .unwrap_or(0)
            })
            .collect();
        let line = |l: &[String]| {
            l.iter()
                .zip(&widths)
                .map(|(x, w)| format!("{x:>w$}"))
                .collect::<Vec<_>>()
                .join("  ")
                + "\n"
        };
        let mut out = line(&self.columns);
        for r in &self.rows {
            out.push_str(&line(r));
        }
        out
    }

    /// `| a | b |` rows under a header and a `|---|` rule.
    pub fn to_markdown(&self) -> String {
        let line = |cells: &[String]| {
            let cells: Vec<String> = cells.iter().map(|c| c.replace('|', "\\|")).collect();
            format!("| {} |\n", cells.join(" | "))
        };
        let mut out = line(&self.columns);
        out.push_str(&format!("|{}\n", "---|".repeat(self.columns.len())));
        for r in &self.rows {
            out.push_str(&line(r));
        }
        out
    }

    /// A header line and one line per row; cells with a comma, quote or newline quoted.
    pub fn to_csv(&self) -> String {
        let field = |c: &String| {
            if c.contains([',', '"', '\n']) {
                format!("\"{}\"", c.replace('"', "\"\""))
            } else {
                c.clone()
            }
        };
        let line = |cells: &[String]| cells.iter().map(field).collect::<Vec<_>>().join(",") + "\n";
        let mut out = line(&self.columns);
        for r in &self.rows {
            out.push_str(&line(r));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn aligned_text_right_aligns_each_column_to_its_widest_cell() {
        let t = Table::new(&["a", "bb"], vec![vec!["100".into(), "x".into()]]);
        assert_eq!(t.to_aligned_text(), "  a  bb\n100   x\n");
    }

    #[test]
    fn markdown_and_csv_quote_what_they_must() {
        let t = Table::new(&["a", "b"], vec![vec!["1|2".into(), "x,\"y\"".into()]]);
        assert_eq!(
            t.to_markdown(),
            "| a | b |\n|---|---|\n| 1\\|2 | x,\"y\" |\n"
        );
        assert_eq!(t.to_csv(), "a,b\n1|2,\"x,\"\"y\"\"\"\n");
    }
}
