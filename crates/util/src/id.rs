//! Names that become paths: a spec's name (its results folder), an experiment's, a chain
//! phase's (a checkpoint link), an external algorithm's. One rule for all of them, so that no
//! name can leave the results folder or collide with one of its own files.

/// The longest name allowed.
pub const MAX_LEN: usize = 64;

/// The rule, as error messages state it.
pub const RULE: &str =
    "1 to 64 of the characters A-Z a-z 0-9 _ . -, starting with a letter, a digit or `_`";

/// `Err` with the rule when `name` is not a valid id: empty, too long, a character outside
/// `[A-Za-z0-9_.-]`, or starting with `.` or `-` (which also rules out `.`, `..` and hidden
/// files, and options on a command line).
pub fn check(name: &str) -> Result<(), String> {
    let first_ok = name.starts_with(|c: char| c.is_ascii_alphanumeric() || c == '_');
    let chars_ok = name.chars().all(|c| c.is_ascii_alphanumeric() || "_.-".contains(c));
    if first_ok && chars_ok && name.len() <= MAX_LEN {
        Ok(())
    } else {
        Err(format!("`{}`: a name becomes a path; use {RULE}", name.escape_debug()))
    }
}

#[cfg(test)]
mod tests {
    use super::check;

    #[test]
    fn names_that_could_leave_a_folder_are_refused() {
        for bad in ["", ".", "..", "../escape", "/abs/path", "a/b", "a\nb", ".hidden", "-x", "a b"]
        {
            let e = check(bad).unwrap_err();
            assert!(e.contains("A-Z a-z 0-9"), "{bad:?}: {e}");
        }
        assert!(check(&"a".repeat(65)).is_err());
        for good in ["fig4a", "fig4a-5seeds", "pole.mass_x2.5", "_x", &"a".repeat(64)] {
            check(good).unwrap();
        }
        assert!(check("a\nb").unwrap_err().contains("a\\nb"), "control characters are escaped");
    }
}
