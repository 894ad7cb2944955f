//! Comma-separated lists as specs write them (`"l1, l2"`): one reading for every crate.

/// `"l1, l2"` -> `["l1", "l2"]`: items trimmed, empty ones dropped.
pub fn split(list: &str) -> Vec<String> {
    list.split(',').map(str::trim).filter(|s| !s.is_empty()).map(String::from).collect()
}
