//! One-line, field-naming messages for scene files that do not parse.
//!
//! The TOML reader reports a byte span; this module turns it into the dotted name of the
//! key it falls on (`mesh.radius_mm`), the line number, and a message without line breaks.

/// The message of a parse error at byte span `span` of `text`.
pub(crate) fn describe(text: &str, message: &str, span: Option<std::ops::Range<usize>>) -> String {
    let mut msg = message
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
        .replace("expected f64", "expected a number")
        .replace("expected i64", "expected an integer");
    if msg.is_empty() {
        msg = "not a valid scene".into();
    }
    let Some(span) = span else {
        return msg;
    };
    let start = floor_char_boundary(text, span.start.min(text.len()));
    let line = text[..start].matches('\n').count() + 1;
    match field_at(text, start, &msg) {
        Some(f) => {
            if let Some(allowed) = allowed_values(&f) {
                if msg.starts_with("unknown variant") {
                    // serde's "unknown variant `x`, expected `a` or `b`": name them all alike
                    let head = msg.split(", expected").next().unwrap_or(&msg).to_string();
                    msg = format!("{head}: expected one of {allowed}");
                } else if !msg.contains("expected") {
                    msg = format!("{msg}: expected one of {allowed}");
                }
            }
            format!("field `{f}` (line {line}): {msg}")
        }
        None => format!("line {line}: {msg}"),
    }
}

fn floor_char_boundary(s: &str, mut i: usize) -> usize {
    while i > 0 && !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// Dotted name of the key whose value (or name) contains byte `pos`.
fn field_at(text: &str, pos: usize, msg: &str) -> Option<String> {
    let lines: Vec<&str> = text[..pos].split('\n').collect();
    let here = lines.len() - 1;
    // The key: an unknown field names itself; otherwise the nearest `key =` at or above.
    let mut key: Option<String> = None;
    if let Some(rest) = msg.strip_prefix("unknown field `") {
        key = rest.split('`').next().map(str::to_string);
    }
    let mut table: Option<String> = None;
    for (k, l) in lines.iter().enumerate().rev() {
        let l = if k == here {
            // the whole current line, not just up to `pos`
            text[pos - l.len()..].split('\n').next().unwrap_or(l)
        } else {
            l
        };
        let t = l.trim();
        if t.starts_with('[') {
            let name = t
                .trim_start_matches('[')
                .split(']')
                .next()
                .unwrap_or("")
                .trim();
            table = Some(name.to_string());
            break;
        }
        if key.is_none() && !t.starts_with('#') {
            if let Some((lhs, _)) = t.split_once('=') {
                let lhs = lhs.trim().trim_matches('"');
                if !lhs.is_empty() && !lhs.contains(['[', '{', ',', ' ']) {
                    key = Some(lhs.to_string());
                }
            }
        }
    }
    match (table, key) {
        (Some(t), Some(k)) if !t.is_empty() && t != k => Some(format!("{t}.{k}")),
        (Some(t), None) if msg.starts_with("unknown field") => Some(t),
        (_, Some(k)) => Some(k),
        (Some(t), None) if !t.is_empty() => Some(t),
        _ => None,
    }
}

/// Allowed values of the scene's enumerated fields.
fn allowed_values(field: &str) -> Option<&'static str> {
    match field {
        "model.phi" => Some("\"zero\", \"free\""),
        "model.ends" => Some("\"clamped\", \"pinned\", \"free\", \"periodic\""),
        "model.energy" => Some("\"quadratic\", \"superquadratic\""),
        "loading.control" => Some("\"displacement\", \"force\""),
        _ => None,
    }
}
