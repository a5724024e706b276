//! CSV as the run folder writes it (RFC 4180): a field is quoted when it holds a comma,
//! a quote or a newline, with `""` for a quote inside.

use anyhow::{Result, bail};

/// A field as CSV writes it: as is, or quoted.
#[must_use]
pub fn field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Split CSV text (RFC 4180: `,` between fields, `"` quoting with `""` inside,
/// records ended by `\n` or `\r\n`, newlines allowed inside quotes) into records,
/// each with the 1-based line it starts on. `file` names the text in errors.
pub fn records(text: &str, file: &str) -> Result<Vec<(usize, Vec<String>)>> {
    let mut records = Vec::new();
    let mut record: Vec<String> = Vec::new();
    let mut field = String::new();
    let (mut line, mut start_line) = (1usize, 1usize);
    let mut in_quotes = false;
    let mut quoted = false;
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        if in_quotes {
            match c {
                '"' if chars.peek() == Some(&'"') => {
                    chars.next();
                    field.push('"');
                }
                '"' => in_quotes = false,
                '\n' => {
                    line += 1;
                    field.push(c);
                }
                _ => field.push(c),
            }
            continue;
        }
        match c {
            '"' if field.is_empty() && !quoted => {
                in_quotes = true;
                quoted = true;
            }
            '"' => bail!("{file}:{line}: stray quote inside an unquoted field"),
            ',' => {
                record.push(std::mem::take(&mut field));
                quoted = false;
            }
            '\r' if chars.peek() == Some(&'\n') => {}
            '\n' => {
                record.push(std::mem::take(&mut field));
                quoted = false;
                records.push((start_line, std::mem::take(&mut record)));
                line += 1;
                start_line = line;
            }
            _ if quoted => bail!("{file}:{line}: text after a closing quote"),
            _ => field.push(c),
        }
    }
    if in_quotes {
        bail!("{file}:{start_line}: quoted field not closed before the end of the file");
    }
    if !field.is_empty() || !record.is_empty() || quoted {
        record.push(field);
        records.push((start_line, record));
    }
    Ok(records)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quotes_commas_and_newlines() {
        let recs = records("a,b,c\n1,\"x, \"\"y\"\"\nz\",\n2,,last\r\n", "t.csv").unwrap();
        assert_eq!(recs.len(), 3);
        assert_eq!(
            recs[1],
            (
                2,
                vec!["1".to_string(), "x, \"y\"\nz".to_string(), String::new()]
            )
        );
        assert_eq!(
            recs[2],
            (4, vec!["2".to_string(), String::new(), "last".to_string()])
        );
        assert!(records("a,\"open\n", "t.csv").is_err());
        assert!(records("a,b\"c\n", "t.csv").is_err());
    }

    #[test]
    fn fields_are_quoted_only_when_needed() {
        assert_eq!(field("plain"), "plain");
        assert_eq!(field("a,b"), "\"a,b\"");
        assert_eq!(field("say \"hi\""), "\"say \"\"hi\"\"\"");
        let line = ["x", "a,b", "q\"", "n\nl"].map(field).join(",");
        let back = records(&line, "t.csv").unwrap();
        assert_eq!(back[0].1, ["x", "a,b", "q\"", "n\nl"]);
    }
}
