//! Line numbers of every key of a TOML document, by path (`experiment[1].env`), so that
//! validation errors can point at the line.

use std::collections::HashMap;

use toml::de::{DeTable, DeValue};
use toml::Spanned;

/// Path → 1-based line of the key (or of the value, for array items).
#[derive(Debug, Default)]
pub struct Lines {
    lines: HashMap<String, usize>,
}

fn line_of(src: &str, offset: usize) -> usize {
    src[..offset.min(src.len())].bytes().filter(|&b| b == b'\n').count() + 1
}

impl Lines {
    /// Indexes `src`; an unparsable document gives an empty index (the parse error is reported
    /// by the caller).
    pub fn new(src: &str) -> Self {
        let mut lines = Lines::default();
        if let Ok(doc) = DeTable::parse(src) {
            lines.table(src, "", doc.get_ref());
        }
        lines
    }

    fn table(&mut self, src: &str, prefix: &str, t: &DeTable<'_>) {
        for (k, v) in t.iter() {
            let path = if prefix.is_empty() {
                k.get_ref().to_string()
            } else {
                format!("{prefix}.{}", k.get_ref())
            };
            self.lines.insert(path.clone(), line_of(src, k.span().start));
            self.value(src, &path, v);
        }
    }

    fn value(&mut self, src: &str, path: &str, v: &Spanned<DeValue<'_>>) {
        match v.get_ref() {
            DeValue::Table(t) => self.table(src, path, t),
            DeValue::Array(items) => {
                for (i, item) in items.iter().enumerate() {
                    let p = format!("{path}[{i}]");
                    self.lines.entry(p.clone()).or_insert_with(|| line_of(src, item.span().start));
                    self.value(src, &p, item);
                }
            }
            _ => {}
        }
    }

    /// The line of `path`, or of its nearest parent that has one.
    pub fn get(&self, path: &str) -> Option<usize> {
        let mut p = path;
        loop {
            if let Some(l) = self.lines.get(p) {
                return Some(*l);
            }
            let cut = p.rfind(['.', '['])?;
            p = &p[..cut];
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn finds_lines_of_nested_keys() {
        let src = "name = \"x\"\n\n[[experiment]]\nkind = \"baseline\"\nenv = \"Hopper-v5\"\n\n[[experiment]]\nkind = \"chain\"\n";
        let l = super::Lines::new(src);
        assert_eq!(l.get("name"), Some(1));
        assert_eq!(l.get("experiment[0].env"), Some(5));
        assert_eq!(l.get("experiment[1].kind"), Some(8));
        assert_eq!(l.get("experiment[1].steps"), Some(7));
    }
}
