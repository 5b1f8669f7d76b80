//! Structure-aware mutation of BVH text for the fuzz test and `examples/fuzz_bvh.rs`: edits a real clip the
//! way broken exporters and truncated downloads do (numbers replaced by non-numbers, NaN, huge or negative
//! counts; lines dropped, duplicated or swapped; keywords exchanged; the file cut short; garbage inserted).

use std::panic::{AssertUnwindSafe, catch_unwind};

use ictrl_motions::{Bvh, HumanMotion, HumanMotionConfig};
use rand::Rng;

/// The seed corpus: shipped clips cut to their hierarchy and first `frames` frames (`Frames:` adjusted), so
/// that each parse is quick.
pub fn corpus(texts: &[String], frames: usize) -> Vec<String> {
    texts
        .iter()
        .map(|text| {
            let lines: Vec<&str> = text.lines().collect();
            let at = lines.iter().position(|l| l.starts_with("Frame Time:")).expect("a Frame Time line");
            let mut out: Vec<String> = lines[..=at].iter().map(|l| l.to_string()).collect();
            for l in &mut out {
                if l.starts_with("Frames:") {
                    *l = format!("Frames: {frames}");
                }
            }
            out.extend(lines[at + 1..(at + 1 + frames).min(lines.len())].iter().map(|l| l.to_string()));
            out.join("\n") + "\n"
        })
        .collect()
}

const ODD_NUMBERS: &[&str] = &[
    "nan", "NaN", "inf", "-inf", "1e309", "-1", "-0", "0", "1e-320", "99999999999999999999", "4294967296", "abc",
    "", "0x10", "1.2.3", "--5", "+", "1e", "٣",
];
const KEYWORDS: &[&str] =
    &["HIERARCHY", "ROOT", "JOINT", "End Site", "OFFSET", "CHANNELS", "MOTION", "Frames:", "Frame Time:", "{", "}"];

/// One mutated input from `base`: 1 to 4 random edits.
pub fn mutate(base: &str, rng: &mut impl Rng) -> String {
    let mut lines: Vec<String> = base.lines().map(str::to_owned).collect();
    for _ in 0..rng.random_range(1..=4) {
        if lines.is_empty() {
            break;
        }
        let i = rng.random_range(0..lines.len());
        match rng.random_range(0..9) {
            0 | 1 => {
                // a number token replaced
                let mut tokens: Vec<String> = lines[i].split_whitespace().map(str::to_owned).collect();
                if !tokens.is_empty() {
                    let t = rng.random_range(0..tokens.len());
                    tokens[t] = ODD_NUMBERS[rng.random_range(0..ODD_NUMBERS.len())].to_string();
                    lines[i] = tokens.join(" ");
                }
            }
            2 => {
                lines.remove(i);
            }
            3 => {
                let l = lines[i].clone();
                lines.insert(i, l);
            }
            4 => {
                let j = rng.random_range(0..lines.len());
                lines.swap(i, j);
            }
            5 => {
                // a keyword replaced by another, or inserted
                let k = KEYWORDS[rng.random_range(0..KEYWORDS.len())];
                if let Some(first) = lines[i].split_whitespace().next().map(str::to_owned) {
                    lines[i] = lines[i].replacen(&first, k, 1);
                } else {
                    lines[i] = k.to_string();
                }
            }
            6 => {
                // a count changed: CHANNELS n, Frames: n
                let counts = ["0", "1", "7", "1000000000", "-3", "18446744073709551615"];
                let c = counts[rng.random_range(0..counts.len())];
                if let Some(l) = lines.iter_mut().filter(|l| l.contains("CHANNELS") || l.starts_with("Frames:")).nth(
                    rng.random_range(0..4),
                ) {
                    let mut tokens: Vec<String> = l.split_whitespace().map(str::to_owned).collect();
                    if tokens.len() > 1 {
                        tokens[1] = c.to_string();
                        *l = tokens.join(" ");
                    }
                }
            }
            7 => {
                // garbage inserted
                let junk = ["\u{0}", "\u{feff}", "{{{{", "}}", "ROOT", "\t\t", "é∂ƒ", "\r", "OFFSET 1 2"];
                let pos = rng.random_range(0..=lines[i].len());
                if lines[i].is_char_boundary(pos) {
                    lines[i].insert_str(pos, junk[rng.random_range(0..junk.len())]);
                }
            }
            _ => {
                // cut short at a random character
                let text = lines.join("\n");
                let mut cut = rng.random_range(0..=text.len());
                while !text.is_char_boundary(cut) {
                    cut -= 1;
                }
                lines = text[..cut].lines().map(str::to_owned).collect();
            }
        }
    }
    lines.join("\n")
}

/// How one input was taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Parsed, and converted to a human motion.
    Accepted,
    /// Parsed, but refused by the human-motion conversion with a message.
    RefusedByConversion,
    /// Refused by the parser with a message and a line number within the file.
    Refused,
}

/// Parses `text` (and converts what parses), failing on a panic, an error without a message or a line number
/// outside the file.
pub fn check(text: &str) -> Result<Outcome, String> {
    let lines = text.lines().count();
    let run = catch_unwind(AssertUnwindSafe(|| match Bvh::parse(text) {
        Err(e) => {
            let msg = e.to_string();
            if msg.is_empty() || e.line == 0 || e.line > lines + 1 {
                return Err(format!("bad error (line {} of {lines}): {msg:?}", e.line));
            }
            Ok(Outcome::Refused)
        }
        Ok(bvh) => {
            // What a user's file goes through: detection, then the conversion it chose.
            match ictrl_motions::import::detect(&bvh, &Default::default()) {
                Ok(report) => {
                    if let Err(e) = HumanMotion::from_bvh(&bvh, &report.settings.config(Some(60.0))) {
                        if e.to_string().is_empty() {
                            return Err("an imported conversion error without a message".into());
                        }
                    }
                }
                Err(e) if e.to_string().is_empty() => return Err("a detection error without a message".into()),
                Err(_) => {}
            }
            match HumanMotion::from_bvh(&bvh, &HumanMotionConfig::default()) {
                Ok(_) => Ok(Outcome::Accepted),
                Err(e) if !e.to_string().is_empty() => Ok(Outcome::RefusedByConversion),
                Err(_) => Err("a conversion error without a message".into()),
            }
        }
    }));
    run.unwrap_or_else(|p| {
        let what = p.downcast_ref::<String>().cloned().or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()));
        Err(format!("panic: {}", what.unwrap_or_default()))
    })
}
