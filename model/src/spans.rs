//! Where a key stands in a robot file's text, for the errors found after
//! parsing (the YAML parser locates only what it rejects itself).

/// Best-effort position of a key in the source, for errors found after
/// parsing: the top-level `key`, optionally its `index`-th sequence item and
/// a `sub` key inside that item. Returns 1-based (line, column).
pub(crate) fn locate(src: &str, key: &str, index: Option<usize>, sub: Option<&str>) -> Option<(usize, usize)> {
    let lines: Vec<&str> = src.lines().collect();
    let is_top = |l: &str| !l.starts_with([' ', '\t', '#', '-']) && !l.trim().is_empty();
    let start = lines.iter().position(|l| {
        l.strip_prefix(key)
            .is_some_and(|rest| rest.trim_start().starts_with(':'))
    })?;
    let end = (start + 1..lines.len())
        .find(|&i| is_top(lines[i]))
        .unwrap_or(lines.len());
    let Some(index) = index else {
        return match sub {
            Some(sub) => find_key(&lines, start, end, sub).or(Some((start + 1, 1))),
            None => Some((start + 1, 1)),
        };
    };
    // Items of a block sequence start with `-`; a flow sequence on the key's
    // line is not split (the key's own line is the best we know).
    let items: Vec<usize> = (start + 1..end)
        .filter(|&i| lines[i].trim_start().starts_with('-'))
        .collect();
    let Some(&first) = items.get(index) else {
        return Some((start + 1, 1));
    };
    let last = items.get(index + 1).copied().unwrap_or(end);
    if let Some(found) = sub.and_then(|sub| find_key(&lines, first, last, sub)) {
        return Some(found);
    }
    let col = lines[first].find('-').unwrap_or(0);
    Some((first + 1, col + 1))
}

/// `key:` within lines `from..to`, as 1-based (line, column).
fn find_key(lines: &[&str], from: usize, to: usize, key: &str) -> Option<(usize, usize)> {
    for (i, line) in lines.iter().enumerate().take(to).skip(from) {
        let mut at = 0;
        while let Some(off) = line[at..].find(key) {
            let col = at + off;
            let before = line[..col].chars().last();
            let after = line[col + key.len()..].trim_start();
            if matches!(before, None | Some(' ' | '{' | ',' | '-')) && after.starts_with(':') {
                return Some((i + 1, col + 1));
            }
            at = col + key.len();
        }
    }
    None
}

/// The position of a serde key path such as `joints[2].sigma` or
/// `units.length`, where the text makes it plain.
pub(crate) fn locate_path(src: &str, path: &str) -> Option<(usize, usize)> {
    let mut parts = path.split('.');
    let head = parts.next()?;
    let sub = parts.next().filter(|s| *s != "?" && !s.is_empty());
    let (top, index) = match head.split_once('[') {
        Some((t, rest)) => (t, rest.trim_end_matches(']').parse().ok()),
        None => (head, None),
    };
    sub?;
    locate(src, top, index, sub)
}

#[cfg(test)]
mod tests {
    use super::{locate, locate_path};

    #[test]
    fn locates_keys_items_and_subkeys() {
        let src = "name: x\njoints:\n  - { sigma: 0, alpha: 0 }\n  - sigma: 1\n    gear: 2\nfixed: [a]\n";
        assert_eq!(locate(src, "joints", None, None), Some((2, 1)));
        assert_eq!(locate(src, "joints", Some(0), Some("alpha")), Some((3, 17)));
        assert_eq!(locate(src, "joints", Some(1), Some("gear")), Some((5, 5)));
        assert_eq!(locate(src, "joints", Some(1), None), Some((4, 3)));
        assert_eq!(locate(src, "fixed", None, None), Some((6, 1)));
        assert_eq!(locate(src, "coupling", None, None), None);
        assert_eq!(locate_path(src, "joints[1].gear"), Some((5, 5)));
        assert_eq!(locate_path(src, "joints[1]"), None);
    }
}
