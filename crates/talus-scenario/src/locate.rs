//! From TOML text to the raw scenario, with errors located at file:line:column, and a
//! locator that finds a key path (`contact.pair[1].friction`) in the text for later errors.

use crate::error::{nearest, ScenarioError};
use crate::schema::RawScenario;
use std::path::{Path, PathBuf};

/// One step of a key path.
#[derive(Debug, Clone, PartialEq)]
pub enum Seg {
    Key(String),
    Index(usize),
}

/// A key path into the scenario document.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct KeyPath(pub Vec<Seg>);

impl KeyPath {
    pub fn root() -> Self {
        KeyPath(vec![])
    }
    pub fn key(&self, k: &str) -> Self {
        let mut p = self.clone();
        p.0.push(Seg::Key(k.to_string()));
        p
    }
    pub fn idx(&self, i: usize) -> Self {
        let mut p = self.clone();
        p.0.push(Seg::Index(i));
        p
    }
}

impl std::fmt::Display for KeyPath {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut first = true;
        for s in &self.0 {
            match s {
                Seg::Key(k) => {
                    if !first {
                        write!(f, ".")?;
                    }
                    write!(f, "{k}")?
                }
                Seg::Index(i) => write!(f, "[{i}]")?,
            }
            first = false;
        }
        Ok(())
    }
}

/// The scenario text with its spans, for locating errors found after parsing.
pub struct Source {
    pub file: PathBuf,
    pub text: String,
    doc: Option<toml_edit::ImDocument<String>>,
}

impl Source {
    pub fn new(file: impl AsRef<Path>, text: String) -> Self {
        let doc = toml_edit::ImDocument::parse(text.clone()).ok();
        Source {
            file: file.as_ref().to_path_buf(),
            text,
            doc,
        }
    }

    /// Byte span of the value (or table header) at `path`, falling back to the nearest
    /// parent that exists.
    pub fn span(&self, path: &KeyPath) -> Option<std::ops::Range<usize>> {
        let doc = self.doc.as_ref()?;
        let mut best = None;
        let mut cur = Node::Table(doc.as_table());
        for seg in &path.0 {
            let next = match (&cur, seg) {
                (Node::Table(t), Seg::Key(k)) => {
                    if let Some(key) = t.key(k) {
                        best = key.span().or(best);
                    }
                    t.get(k).map(Node::Item)
                }
                (Node::Item(it), Seg::Key(k)) => match it {
                    toml_edit::Item::Table(t) => {
                        if let Some(key) = t.key(k) {
                            best = key.span().or(best);
                        }
                        t.get(k).map(Node::Item)
                    }
                    toml_edit::Item::Value(toml_edit::Value::InlineTable(t)) => {
                        if let Some(key) = t.key(k) {
                            best = key.span().or(best);
                        }
                        t.get(k).map(Node::Value)
                    }
                    _ => None,
                },
                (Node::Value(toml_edit::Value::InlineTable(t)), Seg::Key(k)) => {
                    if let Some(key) = t.key(k) {
                        best = key.span().or(best);
                    }
                    t.get(k).map(Node::Value)
                }
                (Node::Item(toml_edit::Item::ArrayOfTables(a)), Seg::Index(i)) => {
                    a.get(*i).map(Node::Table)
                }
                (Node::Item(toml_edit::Item::Value(toml_edit::Value::Array(a))), Seg::Index(i)) => {
                    a.get(*i).map(Node::Value)
                }
                (Node::Value(toml_edit::Value::Array(a)), Seg::Index(i)) => {
                    a.get(*i).map(Node::Value)
                }
                _ => None,
            };
            match next {
                Some(n) => {
                    if let Some(s) = n.span() {
                        best = Some(s);
                    }
                    cur = n;
                }
                None => break,
            }
        }
        best
    }

    /// An error located at `path`.
    pub fn error(&self, path: &KeyPath, message: impl Into<String>) -> ScenarioError {
        let e = ScenarioError::new(&self.file, format!("{}: {}", path, message.into()));
        match self.span(path) {
            Some(s) => e.at(&self.text, s.start),
            None => e,
        }
    }
}

enum Node<'a> {
    Table(&'a toml_edit::Table),
    Item(&'a toml_edit::Item),
    Value(&'a toml_edit::Value),
}

impl Node<'_> {
    fn span(&self) -> Option<std::ops::Range<usize>> {
        match self {
            Node::Table(t) => t.span(),
            Node::Item(i) => i.span(),
            Node::Value(v) => v.span(),
        }
    }
}

/// Words in backticks in a serde message (`unknown field `x`, expected one of `a`, `b``).
fn backticked(s: &str) -> Vec<&str> {
    s.split('`').skip(1).step_by(2).collect()
}

/// Parses scenario text into raw types; errors carry the file, line, column and, for unknown
/// keys or values, the nearest valid one.
pub fn parse(src: &Source) -> Result<RawScenario, ScenarioError> {
    match toml::from_str::<RawScenario>(&src.text) {
        Ok(r) => Ok(r),
        Err(e) => {
            let msg = e.message().trim().to_string();
            let mut err = ScenarioError::new(&src.file, msg.clone());
            if let Some(span) = e.span() {
                err = err.at(&src.text, span.start);
            }
            if msg.starts_with("unknown field") || msg.starts_with("unknown variant") {
                let words = backticked(&msg);
                if let Some((bad, valid)) = words.split_first() {
                    if let Some(n) = nearest(bad, valid.iter().copied()) {
                        err = err.hint(format!("did you mean `{n}`?"));
                    } else if !valid.is_empty() {
                        err = err.hint(format!("valid here: {}", valid.join(", ")));
                    }
                }
            }
            Err(err)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn locates_nested_keys() {
        let text = "name = \"x\"\n[contact.default]\nfriction = 0.5\n[[contact.pair]]\nmaterials = [\"a\", \"b\"]\nfriction = 0.3\n";
        let s = Source::new("t.toml", text.to_string());
        let p = KeyPath::root()
            .key("contact")
            .key("pair")
            .idx(0)
            .key("friction");
        let sp = s.span(&p).unwrap();
        assert_eq!(&text[sp.start..sp.start + 3], "0.3");
        let p = KeyPath::root()
            .key("contact")
            .key("pair")
            .idx(0)
            .key("materials")
            .idx(1);
        let sp = s.span(&p).unwrap();
        assert_eq!(&text[sp.start..sp.end], "\"b\"");
        assert_eq!(p.to_string(), "contact.pair[0].materials[1]");
    }
}
