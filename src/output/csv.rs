//! The one CSV writer of every table freefloat writes (a sweep's rows, a part of a sharded
//! sweep, a log channel dumped by `inspect --csv`): fields joined by commas, each quoted as
//! RFC 4180 says when it holds a comma, a quote or a line break, a line ended by `\n`.

/// A CSV field, quoted when it must be.
fn cell(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// A CSV line: the fields, quoted where they must be, joined by commas, ended by `\n`.
pub fn line(fields: &[String]) -> String {
    let cells: Vec<String> = fields.iter().map(|f| cell(f)).collect();
    cells.join(",") + "\n"
}

#[cfg(test)]
mod tests {
    use super::line;

    #[test]
    fn fields_are_quoted_only_when_they_must_be() {
        let fields = ["1.5", "a,b", "say \"hi\"", "two\nlines", ""].map(String::from);
        assert_eq!(
            line(&fields),
            "1.5,\"a,b\",\"say \"\"hi\"\"\",\"two\nlines\",\n"
        );
    }
}
