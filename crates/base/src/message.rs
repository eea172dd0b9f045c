//! One line for an error and its causes, each said once.
//!
//! Library errors often put their source's text in their own message *and* report the source
//! (`#[source]`), so printing the whole chain says the cause two or three times
//! (`nope.json: reading failed: No such file or directory (os error 2): No such file or
//! directory (os error 2)`). [`one_line`] keeps a cause only when its text is not already part
//! of what was said.

/// The messages of an error chain (outermost first) joined by `": "`, each cause left out when
/// its text already appears in the line so far.
pub fn one_line<I, S>(messages: I) -> String
where
    I: IntoIterator<Item = S>,
    S: AsRef<str>,
{
    let mut line = String::new();
    for m in messages {
        let m = m.as_ref().trim();
        if m.is_empty() || line.contains(m) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(m);
    }
    line
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cause_already_said_is_not_said_again() {
        let chain = [
            "--target",
            "nope.obj: reading failed: No such file or directory (os error 2)",
            "No such file or directory (os error 2)",
        ];
        assert_eq!(one_line(chain), "--target: nope.obj: reading failed: No such file or directory (os error 2)");
        // Causes that add something stay, in order.
        assert_eq!(one_line(["reading rig.toml", "line 3: expected `=`"]), "reading rig.toml: line 3: expected `=`");
        assert_eq!(one_line(Vec::<String>::new()), "");
    }
}
