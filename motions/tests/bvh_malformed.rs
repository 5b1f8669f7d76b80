//! Malformed BVH input gives an error naming the right 1-based line, and never a panic.
//!
//! The inputs are small edits of a real clip (02_01): its hierarchy and first frame lines.

mod common;

use ictrl_motions::{Bvh, BvhError, BvhErrorKind};

/// The lines of 02_01 up to and including `Frame Time:`, and its first few frame lines.
struct Sample {
    header: Vec<String>,
    frames: Vec<String>,
}

impl Sample {
    fn load() -> Self {
        let library = common::library();
        let text = common::clip_text(&library, "cmu_02_01");
        let lines: Vec<String> = text.lines().map(str::to_owned).collect();
        let frame_time = lines
            .iter()
            .position(|l| l.starts_with("Frame Time:"))
            .expect("Frame Time line");
        let header = lines[..=frame_time].to_vec();
        let frames = lines[frame_time + 1..frame_time + 6].to_vec();
        Self { header, frames }
    }

    /// 1-based line number of frame line `i` (0-based).
    fn frame_line(&self, i: usize) -> usize {
        self.header.len() + 1 + i
    }

    /// The header with `Frames:` set to `n`, followed by `frames`.
    fn file(&self, n: usize, frames: &[String]) -> String {
        let mut out = String::new();
        for line in &self.header {
            if line.starts_with("Frames:") {
                out.push_str(&format!("Frames: {n}\n"));
            } else {
                out.push_str(line);
                out.push('\n');
            }
        }
        for line in frames {
            out.push_str(line);
            out.push('\n');
        }
        out
    }
}

fn parse_err(text: &str) -> BvhError {
    match Bvh::parse(text) {
        Ok(_) => panic!("malformed input parsed"),
        Err(e) => e,
    }
}

/// Asserts the error's line and that its message names it.
fn assert_line(error: &BvhError, line: usize) {
    assert_eq!(error.line, line, "{error}");
    assert!(
        error.to_string().contains(&format!("line {line}:")),
        "{error}"
    );
}

#[test]
fn the_sample_itself_parses() {
    let s = Sample::load();
    let bvh = Bvh::parse(&s.file(5, &s.frames)).expect("5 good frames");
    assert_eq!(bvh.num_frames(), 5);
}

#[test]
fn fewer_frame_lines_than_frames_says() {
    let s = Sample::load();
    let e = parse_err(&s.file(5, &s.frames[..3]));
    assert_line(&e, s.frame_line(3));
    assert_eq!(
        e.kind,
        BvhErrorKind::MissingFrames {
            expected: 5,
            found: 3
        }
    );
    assert!(e.to_string().contains("3 of the 5 frame lines"), "{e}");
    // The last frame line cut in half has too few values; that line is named.
    let mut cut = s.frames[..3].to_vec();
    let half = cut[2].len() / 2;
    cut[2].truncate(half);
    let e = parse_err(&s.file(3, &cut));
    assert_line(&e, s.frame_line(2));
}

#[test]
fn hierarchy_cut_off() {
    let s = Sample::load();
    let text: String = s.header[..50].iter().map(|l| format!("{l}\n")).collect();
    let e = parse_err(&text);
    assert_line(&e, 51);
    assert!(matches!(e.kind, BvhErrorKind::UnexpectedEnd { .. }), "{e}");
    // Cut right after MOTION.
    let motion = s
        .header
        .iter()
        .position(|l| l.trim() == "MOTION")
        .expect("MOTION line");
    let text: String = s.header[..=motion]
        .iter()
        .map(|l| format!("{l}\n"))
        .collect();
    assert_line(&parse_err(&text), motion + 2);
}

#[test]
fn wrong_value_count_on_a_frame_line() {
    let s = Sample::load();
    let mut frames = s.frames.clone();
    let values: Vec<&str> = frames[1].split_whitespace().collect();
    frames[1] = values[..95].join(" ");
    let e = parse_err(&s.file(5, &frames));
    assert_line(&e, s.frame_line(1));
    assert_eq!(
        e.kind,
        BvhErrorKind::WrongValueCount {
            frame: 1,
            expected: 96,
            found: 95
        }
    );
    assert!(
        e.to_string().contains("expected 96 values") && e.to_string().contains("got 95"),
        "{e}"
    );

    let mut frames = s.frames.clone();
    frames[4].push_str(" 1.5 2.5");
    let e = parse_err(&s.file(5, &frames));
    assert_line(&e, s.frame_line(4));
    assert_eq!(
        e.kind,
        BvhErrorKind::WrongValueCount {
            frame: 4,
            expected: 96,
            found: 98
        }
    );
}

#[test]
fn non_numeric_value_is_quoted() {
    let s = Sample::load();
    let mut frames = s.frames.clone();
    let mut values: Vec<&str> = frames[2].split_whitespace().collect();
    values[40] = "12.x5";
    frames[2] = values.join(" ");
    let e = parse_err(&s.file(5, &frames));
    assert_line(&e, s.frame_line(2));
    assert_eq!(
        e.kind,
        BvhErrorKind::NotANumber {
            token: "12.x5".into()
        }
    );
    assert!(e.to_string().contains("`12.x5`"), "{e}");

    // In the hierarchy too: a bad OFFSET value on line 4 (`OFFSET 0.00000 0.00000 0.00000`).
    let mut header = s.header.clone();
    header[3] = "\tOFFSET 0.00000 zero 0.00000".into();
    let text: String = header
        .iter()
        .chain(&s.frames)
        .map(|l| format!("{l}\n"))
        .collect();
    let e = parse_err(&text.replace("Frames: 344", "Frames: 5"));
    assert_line(&e, 4);
    assert!(e.to_string().contains("`zero`"), "{e}");
}

#[test]
fn nan_and_infinity_are_rejected() {
    let s = Sample::load();
    for bad in ["NaN", "nan", "inf", "-infinity", "1e999"] {
        let mut frames = s.frames.clone();
        let mut values: Vec<&str> = frames[3].split_whitespace().collect();
        values[7] = bad;
        frames[3] = values.join(" ");
        let e = parse_err(&s.file(5, &frames));
        assert_line(&e, s.frame_line(3));
        assert_eq!(
            e.kind,
            BvhErrorKind::NotFinite { token: bad.into() },
            "{bad}"
        );
    }
}

#[test]
fn empty_file() {
    for text in ["", "\n\n  \n", "\u{feff}"] {
        let e = parse_err(text);
        assert_line(&e, 1);
        assert_eq!(e.kind, BvhErrorKind::Empty);
    }
}

#[test]
fn unknown_channel_name() {
    let s = Sample::load();
    // Line 5 is the root's `CHANNELS 6 Xposition ... Xrotation`.
    assert!(s.header[4].contains("CHANNELS 6"));
    let mut header = s.header.clone();
    header[4] = header[4].replace("Yrotation", "Yrot");
    let text: String = header
        .iter()
        .chain(&s.frames)
        .map(|l| format!("{l}\n"))
        .collect();
    let e = parse_err(&text);
    assert_line(&e, 5);
    assert_eq!(
        e.kind,
        BvhErrorKind::UnknownChannel {
            name: "Yrot".into()
        }
    );
}

#[test]
fn more_frame_lines_than_frames_says() {
    let s = Sample::load();
    let e = parse_err(&s.file(2, &s.frames[..3]));
    assert_line(&e, s.frame_line(2));
    assert_eq!(e.kind, BvhErrorKind::ExtraFrames { expected: 2 });
}

#[test]
fn bad_header_values() {
    let s = Sample::load();
    let frames_line = s
        .header
        .iter()
        .position(|l| l.starts_with("Frames:"))
        .expect("Frames line");
    let text = s.file(5, &s.frames).replace("Frames: 5", "Frames: many");
    let e = parse_err(&text);
    assert_line(&e, frames_line + 1);
    assert!(e.to_string().contains("`many`"), "{e}");

    let text = s
        .file(5, &s.frames)
        .replace("Frame Time: .0083333", "Frame Time: 0");
    let e = parse_err(&text);
    assert_line(&e, frames_line + 2);
    assert!(
        matches!(e.kind, BvhErrorKind::InvalidFrameTime { .. }),
        "{e}"
    );

    let text = s
        .file(5, &s.frames)
        .replace("ROOT Hips", "ROOT Hips\n{\nOFFSET 0 0 0\n}\nROOT Hips");
    let e = parse_err(&text);
    assert_line(&e, 6);
    assert_eq!(
        e.kind,
        BvhErrorKind::DuplicateJointName {
            name: "Hips".into()
        }
    );
}

/// Tiny deterministic generator for the fuzz-style test (no dependency needed).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 33
    }
}

#[test]
fn no_panic_on_any_prefix_or_mutation() {
    let s = Sample::load();
    let text = s.file(5, &s.frames);
    let num_lines = text.lines().count();
    // A prefix that stops before the last frame line lacks a frame, so it must be an error within the file;
    // one that stops inside the last line may still parse (a shortened last number).
    let last_line_start = text[..text.len() - 1].rfind('\n').expect("several lines") + 1;
    for end in (0..text.len()).filter(|&i| text.is_char_boundary(i)) {
        match Bvh::parse(&text[..end]) {
            Err(e) => assert!(e.line >= 1 && e.line <= num_lines + 1, "prefix {end}: {e}"),
            Ok(_) => assert!(
                end > last_line_start,
                "prefix {end} of {} parsed",
                text.len()
            ),
        }
    }
    // Random byte edits: any outcome but a panic.
    let alphabet = b" \t\n{}-.eE0123456789ABCXYZnaif:";
    let mut rng = Lcg(7);
    for _ in 0..3000 {
        let mut bytes = text.clone().into_bytes();
        for _ in 0..1 + rng.next() % 4 {
            let at = (rng.next() as usize) % bytes.len();
            match rng.next() % 3 {
                0 => bytes[at] = alphabet[(rng.next() as usize) % alphabet.len()],
                1 => {
                    bytes.remove(at);
                }
                _ => bytes.insert(at, alphabet[(rng.next() as usize) % alphabet.len()]),
            }
        }
        if let Ok(mutated) = String::from_utf8(bytes)
            && let Err(e) = Bvh::parse(&mutated)
        {
            assert!(e.line >= 1 && e.line <= mutated.lines().count() + 1, "{e}");
        }
    }
}
