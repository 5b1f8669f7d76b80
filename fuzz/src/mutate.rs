//! Mutators that edit real inputs the way broken tools, hand edits and damaged disks do: JSON values of the
//! wrong type or out of range, keys dropped or added, arrays cut or repeated; text lines dropped, duplicated,
//! swapped or cut short, numbers replaced by odd tokens; bytes flipped, overwritten, cut or repeated.

use rand::Rng;
use rand::seq::IndexedRandom;
use serde_json::{Value, json};

/// Tokens that break number parsing or the assumptions after it.
pub const ODD_NUMBERS: &[&str] = &[
    "nan", "NaN", "inf", "-inf", "1e309", "-1e309", "1e308", "-1", "-0", "0", "1e-320", "99999999999999999999",
    "4294967296", "-4294967297", "abc", "", "0x10", "1.2.3", "--5", "+", "1e", "٣", "1e-9", "3.4e38",
];

/// A JSON value that breaks assumptions: wrong types, extremes, long or odd strings, deep nesting.
pub fn nasty(rng: &mut impl Rng) -> Value {
    match rng.random_range(0..16) {
        0 => Value::Null,
        1 => json!(rng.random_bool(0.5)),
        2 => json!(-1),
        3 => json!(0),
        4 => json!(1e308),
        5 => json!(-1e308),
        6 => json!(u64::MAX),
        7 => json!(i64::MIN),
        8 => json!(""),
        9 => json!("x".repeat(rng.random_range(100..5000))),
        10 => json!(["NaN", "inf", "-inf", "1e999", "../../etc/passwd", "δ∞\u{0}", "walk"].choose(rng).copied()),
        11 => json!(rng.random_range(-1e6..1e6)),
        12 => {
            let depth = rng.random_range(1..200);
            let mut v = json!(1);
            for _ in 0..depth {
                v = json!([v]);
            }
            v
        }
        13 => json!({"legs_deg": nasty_number(rng)}),
        14 => json!(vec![nasty_number(rng); rng.random_range(0..300)]),
        _ => nasty_number(rng),
    }
}

/// A number at an edge: negative zero, subnormal, just past a bound, negative, past 32 bits, huge.
pub fn nasty_number(rng: &mut impl Rng) -> Value {
    [json!(-0.0), json!(1e-320), json!(180.000001), json!(-5), json!(4_294_967_296u64), json!(0.5), json!(1_000_000)]
        .choose(rng)
        .cloned()
        .unwrap_or(Value::Null)
}

/// A number near `x`: scaled, negated, nudged, or pushed to an extreme (structure kept, meaning broken).
fn perturbed(x: f64, rng: &mut impl Rng) -> Value {
    let y = match rng.random_range(0..6) {
        0 => -x,
        1 => x * rng.random_range(-1e3..1e3),
        2 => x + rng.random_range(-1.0..1.0),
        3 => x * 1e200,
        4 => 0.0,
        _ => x * (1.0 + rng.random_range(-1e-3..1e-3)),
    };
    serde_json::Number::from_f64(y).map_or(Value::Null, Value::Number)
}

/// One structure-aware edit somewhere in `v`, reaching down through objects and arrays. `seeds` are other
/// valid values of the same kind: a key's value may be taken from one of them.
pub fn json_value(v: &mut Value, rng: &mut impl Rng, seeds: &[Value]) {
    match v {
        Value::Object(map) if !map.is_empty() && rng.random_bool(0.8) => {
            let keys: Vec<String> = map.keys().cloned().collect();
            let Some(key) = keys.choose(rng).cloned() else { return };
            match rng.random_range(0..6) {
                0 => {
                    map.remove(&key);
                }
                1 => {
                    let extra = ["extra", "kind", "type", "format", "δ", ""].choose(rng).copied().unwrap_or("x");
                    map.insert(extra.to_string(), nasty(rng));
                }
                2 => {
                    // A value from another seed at the same key, or anything.
                    let other = seeds.choose(rng).and_then(|s| s.get(&key)).cloned().unwrap_or_else(|| nasty(rng));
                    map.insert(key, other);
                }
                _ => {
                    if let Some(inner) = map.get_mut(&key) {
                        json_value(inner, rng, seeds);
                    }
                }
            }
        }
        Value::Array(items) if !items.is_empty() && rng.random_bool(0.8) => {
            let i = rng.random_range(0..items.len());
            match rng.random_range(0..6) {
                0 => {
                    items.remove(i);
                }
                1 => {
                    let copy = items[i].clone();
                    items.insert(i, copy);
                }
                2 => items.truncate(i),
                _ => json_value(&mut items[i], rng, seeds),
            }
        }
        Value::Number(n) if rng.random_bool(0.6) => {
            *v = perturbed(n.as_f64().unwrap_or(0.0), rng);
        }
        _ => *v = nasty(rng),
    }
}

/// A text-level edit at a random character boundary: cut short, a stray token inserted, or the text doubled.
pub fn text_edit(text: &mut String, rng: &mut impl Rng) {
    if text.is_empty() {
        return;
    }
    let at = rng.random_range(0..text.len());
    let at = (0..=at).rev().find(|&i| text.is_char_boundary(i)).unwrap_or(0);
    match rng.random_range(0..3) {
        0 => text.truncate(at),
        1 => text.insert_str(at, ["{", "]", "\"", ",", "\\u", "\u{7f}", "null", "\n", "="].choose(rng).copied().unwrap_or("")),
        _ => *text = format!("{text}{text}"),
    }
}

/// A mutated JSON text of `base`: one to three structural edits, sometimes a text-level edit on top.
pub fn json_text(base: &Value, seeds: &[Value], rng: &mut impl Rng) -> String {
    let mut v = base.clone();
    for _ in 0..rng.random_range(1..=3) {
        json_value(&mut v, rng, seeds);
    }
    let mut text = v.to_string();
    if rng.random_bool(0.15) {
        text_edit(&mut text, rng);
    }
    text
}

/// One to four line-level edits of a text format (TOML, XML): a number token replaced by an odd one, a line
/// dropped, duplicated or swapped with another, a quoted value moved from another line, the text cut short,
/// garbage inserted.
pub fn lines(text: &str, rng: &mut impl Rng) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    for _ in 0..rng.random_range(1..=4) {
        if lines.is_empty() {
            break;
        }
        let i = rng.random_range(0..lines.len());
        match rng.random_range(0..8) {
            0 | 1 => lines[i] = replace_number(&lines[i], rng),
            2 => {
                lines.remove(i);
            }
            3 => {
                let copy = lines[i].clone();
                lines.insert(i, copy);
            }
            4 => {
                let j = rng.random_range(0..lines.len());
                lines.swap(i, j);
            }
            5 => {
                // A quoted value of another line (a name, a number list, a path) in place of this line's.
                let j = rng.random_range(0..lines.len());
                if let (Some(a), Some(b)) = (quoted(&lines[i], rng), quoted(&lines[j], rng)) {
                    let other = lines[j][b.0..b.1].to_string();
                    lines[i].replace_range(a.0..a.1, &other);
                }
            }
            6 => {
                let keep = rng.random_range(0..=lines[i].len());
                let keep = (0..=keep).rev().find(|&k| lines[i].is_char_boundary(k)).unwrap_or(0);
                lines[i].truncate(keep);
                lines.truncate(i + 1);
            }
            _ => {
                let garbage = ["<", "/>", "\"", "[[", "]]", "= =", "<joint>", "</robot>", "\u{0}", "é"];
                lines.insert(i, garbage.choose(rng).copied().unwrap_or("").to_string());
            }
        }
    }
    lines.join("\n") + "\n"
}

/// `line` with one numeric token (inside quotes or bare) replaced by an odd number.
fn replace_number(line: &str, rng: &mut impl Rng) -> String {
    let bytes = line.as_bytes();
    let mut spans = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i].is_ascii_digit() || (bytes[i] == b'-' && bytes.get(i + 1).is_some_and(u8::is_ascii_digit)) {
            let start = i;
            i += 1;
            while i < bytes.len() && (bytes[i].is_ascii_digit() || b".eE-+".contains(&bytes[i])) {
                i += 1;
            }
            spans.push((start, i));
        } else {
            i += 1;
        }
    }
    let Some(&(a, b)) = spans.choose(rng) else { return line.to_string() };
    let odd = ODD_NUMBERS.choose(rng).copied().unwrap_or("nan");
    format!("{}{odd}{}", &line[..a], &line[b..])
}

/// The byte span of one quoted value's contents in `line`, if it has any.
fn quoted(line: &str, rng: &mut impl Rng) -> Option<(usize, usize)> {
    let quotes: Vec<usize> = line.match_indices('"').map(|(i, _)| i).collect();
    let pairs: Vec<(usize, usize)> = quotes.chunks_exact(2).map(|p| (p[0] + 1, p[1])).collect();
    pairs.choose(rng).copied()
}

/// One to four byte-level edits of a binary file: bits flipped, a run overwritten with 0x00 or 0xff, a
/// little-endian length or count at a random offset set to an extreme, the file cut, a range repeated or
/// removed.
pub fn bytes(data: &[u8], rng: &mut impl Rng) -> Vec<u8> {
    let mut out = data.to_vec();
    for _ in 0..rng.random_range(1..=4) {
        if out.is_empty() {
            break;
        }
        let i = rng.random_range(0..out.len());
        match rng.random_range(0..7) {
            0 | 1 => out[i] ^= 1 << rng.random_range(0..8),
            2 => {
                let fill = if rng.random_bool(0.5) { 0x00 } else { 0xff };
                let end = (i + rng.random_range(1..64)).min(out.len());
                out[i..end].fill(fill);
            }
            3 => {
                // Early offsets hold headers, lengths and counts: aim there more often.
                let at = if rng.random_bool(0.5) { rng.random_range(0..out.len().min(256)) } else { i };
                let value: u64 = *[0, 1, u64::from(u32::MAX), u64::MAX, 1 << 40, 0x7fff_ffff].choose(rng).unwrap_or(&0);
                let width = if rng.random_bool(0.5) { 4 } else { 8 };
                let le = value.to_le_bytes();
                for (k, byte) in le.iter().take(width).enumerate() {
                    if let Some(b) = out.get_mut(at + k) {
                        *b = *byte;
                    }
                }
            }
            4 => out.truncate(i),
            5 => {
                let end = (i + rng.random_range(1..4096)).min(out.len());
                let copy = out[i..end].to_vec();
                out.splice(i..i, copy);
            }
            _ => {
                let end = (i + rng.random_range(1..4096)).min(out.len());
                out.drain(i..end);
            }
        }
    }
    out
}
