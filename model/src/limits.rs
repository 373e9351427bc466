//! What no robot file has, refused before anything is parsed: a file so
//! large, brackets so deep or a chain so long that reading it would cost
//! more than any robot is worth. Every step after these checks is linear
//! in the file (the YAML parser's cost grows with the square of the flow
//! nesting depth: 100,000 nested brackets took 24 s).

use crate::error::ModelError;

/// The largest robot or setup file read: 1 MiB (a 1,000-joint table is
/// about 60 KB).
pub const MAX_FILE_BYTES: usize = 1 << 20;

/// The deepest nesting of flow brackets (`[`, `{`): 32 (a robot file needs
/// 3: a joint's map, its limits, a coupling row).
pub const MAX_FLOW_DEPTH: usize = 32;

/// The most joints in a chain: 1,000 (the longest serial robots, snakes
/// included, have a few dozen).
pub const MAX_JOINTS: usize = 1000;

/// The largest URDF read: 32 MiB (an expanded humanoid's is a few hundred
/// KB; meshes are files of their own).
pub const MAX_URDF_BYTES: usize = 32 << 20;

/// The most mistakes one pass reports (the first ones in file order; the
/// count of the others is said).
pub const MAX_MISTAKES: usize = 50;

/// The text of `path`, read no further than one byte past
/// [`MAX_FILE_BYTES`] (what [`check_yaml`] then refuses): a huge file, or
/// a device that never ends, costs no more than that.
pub fn read_text(path: &std::path::Path) -> std::io::Result<String> {
    read_at_most(path, MAX_FILE_BYTES)
}

/// The text of `path`, read no further than one byte past `limit` (the
/// caller refuses a text longer than `limit`).
pub fn read_at_most(path: &std::path::Path, limit: usize) -> std::io::Result<String> {
    use std::io::Read;
    let mut text = String::new();
    std::fs::File::open(path)?
        .take(limit as u64 + 1)
        .read_to_string(&mut text)?;
    Ok(text)
}

/// Refuses YAML text `src` of `file` (a robot or setup file) that is over
/// [`MAX_FILE_BYTES`] or nests flow brackets deeper than
/// [`MAX_FLOW_DEPTH`], at the bracket that goes too deep. Brackets inside
/// quotes and comments are not counted; a plain scalar's are (a few would
/// not reach the limit).
pub fn check_yaml(src: &str, file: &str) -> Result<(), ModelError> {
    if src.len() > MAX_FILE_BYTES {
        return Err(ModelError::new(
            file,
            "",
            format!(
                "the file is larger than {MAX_FILE_BYTES} bytes, the most etalon reads of a robot or setup file (a 1,000-joint table is about 60 KB)"
            ),
        ));
    }
    let mut depth = 0usize;
    let (mut line, mut column) = (1usize, 0usize);
    let mut quote: Option<char> = None;
    let mut comment = false;
    // The character before, for what starts a quote or a comment.
    let mut before = '\n';
    let mut chars = src.chars().peekable();
    while let Some(ch) = chars.next() {
        column += 1;
        if ch == '\n' {
            line += 1;
            column = 0;
            comment = false;
            before = ch;
            continue;
        }
        if comment {
            continue;
        }
        match quote {
            Some('"') if ch == '\\' => {
                // An escaped character of a double-quoted scalar.
                if chars.next_if(|&c| c != '\n').is_some() {
                    column += 1;
                }
            }
            Some(q) if ch == q => {
                // '' inside a single-quoted scalar is a quote.
                if q == '\'' && chars.next_if_eq(&'\'').is_some() {
                    column += 1;
                } else {
                    quote = None;
                }
            }
            Some(_) => {}
            None => match ch {
                '#' if before.is_whitespace() => comment = true,
                '"' | '\'' if before.is_whitespace() || matches!(before, '[' | '{' | ',' | ':') => quote = Some(ch),
                '[' | '{' => {
                    depth += 1;
                    if depth > MAX_FLOW_DEPTH {
                        return Err(ModelError::new(
                            file,
                            "",
                            format!(
                                "brackets nested {depth} deep; etalon reads YAML nested up to {MAX_FLOW_DEPTH} (a robot file needs 3)"
                            ),
                        )
                        .at(Some((line, column))));
                    }
                }
                ']' | '}' => depth = depth.saturating_sub(1),
                _ => {}
            },
        }
        before = ch;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_chain_past_the_joint_limit_is_refused_at_its_first_joint_too_many() {
        let chain = |n: usize| {
            let joint = "  - { sigma: 0, alpha: 0, d: 0.1, theta: 0, r: 0 }\n";
            format!("name: long\njoints:\n{}", joint.repeat(n))
        };
        assert_eq!(
            crate::Model::from_yaml_str(&chain(MAX_JOINTS), "ok.yaml")
                .unwrap()
                .joints
                .len(),
            MAX_JOINTS
        );
        let e = crate::Model::from_yaml_str(&chain(MAX_JOINTS + 1), "long.yaml").unwrap_err();
        assert_eq!((e.key.as_str(), e.line), ("joints[1000]", Some(MAX_JOINTS + 3)));
    }

    #[test]
    fn a_file_is_read_no_further_than_past_the_limit() {
        let path = std::env::temp_dir().join(format!("etalon-limits-{}.yaml", std::process::id()));
        std::fs::write(&path, "#".repeat(3 * MAX_FILE_BYTES)).unwrap();
        let text = read_text(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        assert_eq!(text.len(), MAX_FILE_BYTES + 1);
        assert!(check_yaml(&text, "big.yaml").is_err());
    }

    #[test]
    fn deep_brackets_are_refused_where_they_go_too_deep() {
        let deep = format!("name: x\njoints: {}{}\n", "[".repeat(40), "]".repeat(40));
        let e = check_yaml(&deep, "deep.yaml").unwrap_err();
        assert_eq!((e.line, e.column), (Some(2), Some(9 + MAX_FLOW_DEPTH)));
        assert!(e.message.contains("nested 33 deep"), "{}", e.message);
        // At the limit, and brackets that only look deep, pass.
        let ok = format!("joints: {}{}\n", "[".repeat(32), "]".repeat(32));
        assert!(check_yaml(&ok, "ok.yaml").is_ok());
        let quoted = format!(
            "name: '{}'\nnote: \"{}\" # {}\nother: 'it''s [' \n",
            "[".repeat(40),
            "{\\\"".repeat(40),
            "[".repeat(40)
        );
        assert!(
            check_yaml(&quoted, "q.yaml").is_ok(),
            "{:?}",
            check_yaml(&quoted, "q.yaml")
        );
    }

    #[test]
    fn a_text_past_the_size_limit_is_refused_before_it_is_parsed() {
        let big = "#".repeat(MAX_FILE_BYTES + 1);
        let e = check_yaml(&big, "big.yaml").unwrap_err();
        assert!(
            e.message.contains(&format!("larger than {MAX_FILE_BYTES} bytes")),
            "{}",
            e.message
        );
        assert!(check_yaml(&"#".repeat(MAX_FILE_BYTES), "ok.yaml").is_ok());
    }
}
