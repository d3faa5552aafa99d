//! Writing a result into a food file: the `DmpParams(…)` entry is replaced in the text, everything
//! else (comments, layout, the order of fields) stays byte for byte, and the edited text must read
//! back, with `sous-food`, as the food with exactly the new entry.

use crate::error::EditError;
use sous_food::{DmpParams, FoodFile};
use std::path::Path;

/// `text` with its `DmpParams(…)` entry replaced by `dmp`, indented like the line it starts on.
/// Checked: the result parses as a food file whose `dmp` is `dmp` and whose other fields are those
/// of `text`.
pub fn replace_dmp(text: &str, dmp: &DmpParams, path: &Path) -> Result<String, EditError> {
    let old = FoodFile::from_str(text, path).map_err(|e| EditError::Check {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let (start, end) = dmp_span(text, path)?;
    let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
    let indent: String = text[line_start..start]
        .chars()
        .take_while(|c| c.is_whitespace())
        .collect();
    let config = ron::ser::PrettyConfig::new()
        .struct_names(true)
        .indentor("    ")
        .new_line("\n")
        .compact_arrays(true)
        .escape_strings(false);
    let entry = ron::ser::to_string_pretty(dmp, config).map_err(|e| EditError::Serialize {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let entry = entry.replace('\n', &format!("\n{indent}"));
    let edited = format!("{}{entry}{}", &text[..start], &text[end..]);
    let check = |message: String| EditError::Check {
        path: path.to_path_buf(),
        message,
    };
    let new = FoodFile::from_str(&edited, path).map_err(|e| check(e.to_string()))?;
    if new.dmp != *dmp {
        return Err(check(format!("its dmp reads as {:?}", new.dmp)));
    }
    let expected = FoodFile {
        dmp: dmp.clone(),
        ..old
    };
    if expected != new {
        return Err(check("a field other than dmp changed".into()));
    }
    Ok(edited)
}

/// The byte range of the one `DmpParams(…)` entry of a food file's text, from its name to its closing
/// parenthesis; strings (plain and raw) and comments (line and nested block) are skipped, so a `(`
/// or `DmpParams` inside them does not count.
pub fn dmp_span(text: &str, path: &Path) -> Result<(usize, usize), EditError> {
    const NAME: &str = "DmpParams";
    let code = code_mask(text);
    let bytes = text.as_bytes();
    let is_ident = |b: u8| b.is_ascii_alphanumeric() || b == b'_';
    let mut starts = Vec::new();
    for (i, _) in text.match_indices(NAME) {
        let after = i + NAME.len();
        let bounded =
            (i == 0 || !is_ident(bytes[i - 1])) && bytes.get(after).is_none_or(|b| !is_ident(*b));
        if !(code[i] && bounded) {
            continue;
        }
        let open = (after..bytes.len()).find(|&j| code[j] && !bytes[j].is_ascii_whitespace());
        if let Some(open) = open.filter(|&j| bytes[j] == b'(') {
            starts.push((i, open));
        }
    }
    let [(start, open)] = starts[..] else {
        return Err(EditError::Entry {
            path: path.to_path_buf(),
            found: starts.len(),
        });
    };
    let mut depth = 0usize;
    for j in open..bytes.len() {
        if !code[j] {
            continue;
        }
        match bytes[j] {
            b'(' => depth += 1,
            b')' => {
                depth -= 1;
                if depth == 0 {
                    return Ok((start, j + 1));
                }
            }
            _ => {}
        }
    }
    Err(EditError::Unclosed {
        path: path.to_path_buf(),
    })
}

/// For each byte of `text`, whether it is code (not inside a string or a comment).
fn code_mask(text: &str) -> Vec<bool> {
    let b = text.as_bytes();
    let mut mask = vec![true; b.len()];
    let mut i = 0;
    while i < b.len() {
        let rest = &b[i..];
        let skip_to = if rest.starts_with(b"//") {
            b[i..]
                .iter()
                .position(|&c| c == b'\n')
                .map_or(b.len(), |p| i + p)
        } else if rest.starts_with(b"/*") {
            let (mut depth, mut j) = (0usize, i);
            while j < b.len() {
                if b[j..].starts_with(b"/*") {
                    depth += 1;
                    j += 2;
                } else if b[j..].starts_with(b"*/") {
                    depth -= 1;
                    j += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    j += 1;
                }
            }
            j
        } else if rest[0] == b'"' {
            let mut j = i + 1;
            while j < b.len() && b[j] != b'"' {
                j += if b[j] == b'\\' { 2 } else { 1 };
            }
            (j + 1).min(b.len())
        } else if rest[0] == b'r'
            && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_'))
        {
            let hashes = rest[1..].iter().take_while(|&&c| c == b'#').count();
            if rest.get(1 + hashes) == Some(&b'"') {
                let close: Vec<u8> = std::iter::once(b'"')
                    .chain(std::iter::repeat_n(b'#', hashes))
                    .collect();
                let body = i + 2 + hashes;
                b[body..]
                    .windows(close.len())
                    .position(|w| w == close.as_slice())
                    .map_or(b.len(), |p| body + p + close.len())
            } else {
                i + 1
            }
        } else {
            i + 1
        };
        if skip_to > i + 1 || rest[0] == b'"' {
            for m in &mut mask[i..skip_to] {
                *m = false;
            }
        }
        i = skip_to.max(i + 1);
    }
    mask
}

#[cfg(test)]
mod tests {
    use super::*;
    use sous_food::Tuning;

    fn foods_dir() -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../foods")
    }

    fn tuned(previous: &DmpParams) -> DmpParams {
        DmpParams {
            phi_x: 1.234,
            phi_z: 3.5,
            source: "sous tune".into(),
            tuned: Some(Tuning {
                command: "sous tune --food x --seeds 3".into(),
                seeds: vec![1, 2, 3],
                slices: 2,
                restarts: 2,
                generations: 8,
                population: 6,
                episodes: 291,
                objective: 1.875,
                before: (previous.phi_x, previous.phi_z),
                before_objective: Some(2.5),
                previous_source: previous.source.clone(),
                date: "2026-12-17".into(),
                sous: "0.1.0".into(),
            }),
        }
    }

    #[test]
    fn every_shipped_food_file_takes_a_tuned_entry_and_keeps_the_rest() {
        let mut n = 0;
        for entry in std::fs::read_dir(foods_dir()).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_none_or(|x| x != "ron") {
                continue;
            }
            let text = std::fs::read_to_string(&path).unwrap();
            let food = FoodFile::from_str(&text, &path).unwrap();
            let dmp = tuned(&food.dmp);
            let edited = replace_dmp(&text, &dmp, &path).unwrap();
            let (start, end) = dmp_span(&text, &path).unwrap();
            // Everything before and after the entry is kept byte for byte.
            assert!(edited.starts_with(&text[..start]), "{}", path.display());
            assert!(edited.ends_with(&text[end..]), "{}", path.display());
            assert_eq!(FoodFile::from_str(&edited, &path).unwrap().dmp, dmp);
            // Tuning again replaces the tuned entry.
            let again = replace_dmp(&edited, &tuned(&dmp), &path).unwrap();
            assert_eq!(FoodFile::from_str(&again, &path).unwrap().dmp.phi_x, 1.234);
            n += 1;
        }
        assert!(n >= 20);
    }

    #[test]
    fn strings_and_comments_do_not_count() {
        let path = foods_dir().join("carrot.ron");
        let text = std::fs::read_to_string(&path).unwrap();
        let noisy = text
            .replacen(
                "Food(",
                "/* DmpParams( in a /* nested */ comment */ Food(\n    // DmpParams(\n",
                1,
            )
            .replacen("notes: \"\"", "notes: r#\"DmpParams(\"#", 1)
            .replacen(
                "source: \"estimate:",
                "source: \"DmpParams(\\\" estimate:",
                1,
            );
        let food = FoodFile::from_str(&noisy, &path).unwrap();
        let edited = replace_dmp(&noisy, &tuned(&food.dmp), &path).unwrap();
        assert!(edited.contains("/* DmpParams( in a /* nested */ comment */"));
        assert!(edited.contains("notes: r#\"DmpParams(\"#"));
        let twice = format!("{text}\n// DmpParams(phi_x: 1)\n");
        assert!(dmp_span(&twice, &path).is_ok());
        let e = dmp_span("Food(dmp: DmpParams(phi_x: 1, x: DmpParams(", &path).unwrap_err();
        assert!(matches!(e, EditError::Entry { found: 2, .. }), "{e}");
        let e = dmp_span("Food(dmp: DmpParams(phi_x: (1)", &path).unwrap_err();
        assert!(matches!(e, EditError::Unclosed { .. }), "{e}");
    }
}
