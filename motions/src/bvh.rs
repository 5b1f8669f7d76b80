//! BVH (Biovision Hierarchy) motion files: the parsed [`Bvh`] and its parser.
//!
//! A BVH file has two parts:
//!
//! ```text
//! HIERARCHY
//! ROOT Hips
//! {
//!     OFFSET 0 0 0
//!     CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
//!     JOINT LHipJoint
//!     {
//!         OFFSET 0 0 0
//!         CHANNELS 3 Zrotation Yrotation Xrotation
//!         ...
//!             End Site
//!             {
//!                 OFFSET 0 -1.2 0
//!             }
//!     }
//! }
//! MOTION
//! Frames: 344
//! Frame Time: .0083333
//! <one line per frame: one value per channel, in hierarchy order>
//! ```
//!
//! The hierarchy is read as a stream of whitespace-separated tokens (so line breaks there do not matter);
//! the motion part is read line by line, one frame per non-blank line. Values are kept exactly as written:
//! lengths in the file's units, angles in degrees, axes as in the file. Unit and axis conversion happen in
//! [`crate::human`].
//!
//! Every error is a [`BvhError`] naming the 1-based line where the problem is. For a file that ends too early
//! that is the line just past the end, where the missing content was expected. The parser never panics,
//! recurses or pre-allocates more than the input's size, whatever the input.

use nalgebra::Vector3;
use std::fmt;
use std::str::{Lines, SplitWhitespace};

/// One BVH channel: a translation or a rotation about one of the file's axes.
///
/// Translations are in the file's length unit, rotations in degrees.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Channel {
    Xposition,
    Yposition,
    Zposition,
    Xrotation,
    Yrotation,
    Zrotation,
}

impl Channel {
    /// The channel named exactly as in a `CHANNELS` line (`Xposition`, ..., `Zrotation`).
    pub fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "Xposition" => Self::Xposition,
            "Yposition" => Self::Yposition,
            "Zposition" => Self::Zposition,
            "Xrotation" => Self::Xrotation,
            "Yrotation" => Self::Yrotation,
            "Zrotation" => Self::Zrotation,
            _ => return None,
        })
    }

    /// The name as written in a `CHANNELS` line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Xposition => "Xposition",
            Self::Yposition => "Yposition",
            Self::Zposition => "Zposition",
            Self::Xrotation => "Xrotation",
            Self::Yrotation => "Yrotation",
            Self::Zrotation => "Zrotation",
        }
    }

    /// The file axis this channel moves along or turns about: 0 = X, 1 = Y, 2 = Z.
    pub fn axis_index(self) -> usize {
        match self {
            Self::Xposition | Self::Xrotation => 0,
            Self::Yposition | Self::Yrotation => 1,
            Self::Zposition | Self::Zrotation => 2,
        }
    }

    /// True for `*rotation` channels (degrees), false for `*position` channels (length units).
    pub fn is_rotation(self) -> bool {
        matches!(self, Self::Xrotation | Self::Yrotation | Self::Zrotation)
    }
}

impl fmt::Display for Channel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// One joint of the hierarchy (`ROOT` or `JOINT`), in the file's units and axes.
#[derive(Debug, Clone, PartialEq)]
pub struct BvhJoint {
    /// The name after `ROOT`/`JOINT`.
    pub name: String,
    /// Index of the parent joint in [`Bvh::joints`]; `None` for a root. Parents come before their children.
    pub parent: Option<usize>,
    /// `OFFSET`: the joint's position in its parent's frame at zero angles, file length units.
    pub offset: Vector3<f64>,
    /// `CHANNELS`, in the order listed (which is also the order of the rotation product).
    pub channels: Vec<Channel>,
    /// Index of this joint's first value within a frame line; its values are
    /// `frame[first_channel..first_channel + channels.len()]`.
    pub first_channel: usize,
    /// `OFFSET` of the joint's `End Site`, if it has one, file length units in this joint's frame.
    pub end_site: Option<Vector3<f64>>,
}

/// A parsed BVH file: the joint hierarchy and the raw channel values of every frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Bvh {
    joints: Vec<BvhJoint>,
    frame_time_s: f64,
    num_channels: usize,
    num_frames: usize,
    /// Row-major `[frame][channel]`, `num_frames * num_channels` values.
    values: Vec<f64>,
}

impl Bvh {
    /// Parses BVH text (LF or CRLF line endings; a leading UTF-8 byte-order mark is ignored).
    pub fn parse(text: &str) -> Result<Self, BvhError> {
        Parser::new(text).parse()
    }

    /// All joints in file order (depth-first, parents before children).
    pub fn joints(&self) -> &[BvhJoint] {
        &self.joints
    }

    /// Index of the joint called `name` in [`Bvh::joints`].
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// `Frame Time:` as written, seconds per frame.
    pub fn frame_time_s(&self) -> f64 {
        self.frame_time_s
    }

    /// Frame rate in frames per second: `1 / frame_time_s`, rounded to the nearest integer when it is within
    /// 0.01 % of it, because writers truncate the frame time (`.0083333` means 120 fps, not 120.0005 fps).
    pub fn fps(&self) -> f64 {
        let raw = 1.0 / self.frame_time_s;
        let rounded = raw.round();
        if rounded > 0.0 && (raw - rounded).abs() <= 1e-4 * raw {
            rounded
        } else {
            raw
        }
    }

    /// Number of frames (the value of `Frames:`).
    pub fn num_frames(&self) -> usize {
        self.num_frames
    }

    /// Number of values per frame line (the sum of all joints' channel counts).
    pub fn num_channels(&self) -> usize {
        self.num_channels
    }

    /// The channel values of frame `index` (0-based, frame 0 is the first line after `Frame Time:`).
    pub fn frame(&self, index: usize) -> Option<&[f64]> {
        let start = index.checked_mul(self.num_channels)?;
        let end = start.checked_add(self.num_channels)?;
        self.values.get(start..end)
    }

    /// The channel values of every frame, in order.
    pub fn frames(&self) -> impl Iterator<Item = &[f64]> + '_ {
        (0..self.num_frames).filter_map(|i| self.frame(i))
    }
}

/// A BVH syntax or content error, with the 1-based line number it was found on.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("BVH line {line}: {kind}")]
pub struct BvhError {
    /// 1-based line number. For input that ends too early it is the line just past the last one.
    pub line: usize,
    /// What was wrong.
    pub kind: BvhErrorKind,
}

/// What was wrong in a BVH file; see [`BvhError`] for where.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BvhErrorKind {
    #[error("the file is empty (expected `HIERARCHY`)")]
    Empty,
    #[error("the file ends early: expected {expected}")]
    UnexpectedEnd { expected: String },
    #[error("expected {expected}, found `{found}`")]
    UnexpectedToken { expected: String, found: String },
    #[error("`{token}` is not a number")]
    NotANumber { token: String },
    #[error("`{token}` is not a finite number (NaN or infinity)")]
    NotFinite { token: String },
    #[error("expected a non-negative integer for {what}, found `{token}`")]
    NotACount { what: &'static str, token: String },
    #[error(
        "unknown channel name `{name}` (expected Xposition, Yposition, Zposition, Xrotation, Yrotation or Zrotation)"
    )]
    UnknownChannel { name: String },
    #[error("joint `{joint}` has a second {field}")]
    DuplicateField { joint: String, field: &'static str },
    #[error("joint `{joint}` has no OFFSET")]
    MissingOffset { joint: String },
    #[error("a second joint is named `{name}`")]
    DuplicateJointName { name: String },
    #[error("`Frame Time:` must be a positive number of seconds, found `{token}`")]
    InvalidFrameTime { token: String },
    #[error("the file ends after {found} of the {expected} frame lines declared by `Frames:`")]
    MissingFrames { expected: usize, found: usize },
    #[error("more frame lines than the {expected} declared by `Frames:`")]
    ExtraFrames { expected: usize },
    #[error("frame {frame} (0-based): expected {expected} values, one per channel, got {found}")]
    WrongValueCount {
        frame: usize,
        expected: usize,
        found: usize,
    },
}

/// Splits the hierarchy into tokens, remembering each token's line; hands the remaining lines over to the
/// line-based motion reader.
struct Tokens<'a> {
    lines: Lines<'a>,
    words: SplitWhitespace<'a>,
    /// Line number of the line `words` comes from (0 before the first line).
    line: usize,
}

impl<'a> Tokens<'a> {
    fn new(text: &'a str) -> Self {
        Self {
            lines: text.lines(),
            words: "".split_whitespace(),
            line: 0,
        }
    }

    /// The next token and its line number.
    fn next(&mut self) -> Option<(usize, &'a str)> {
        loop {
            if let Some(word) = self.words.next() {
                return Some((self.line, word));
            }
            let line = self.lines.next()?;
            self.line += 1;
            self.words = line.split_whitespace();
        }
    }

    /// The line just past the last one, where content missing at the end of the file was expected.
    fn end_line(&self) -> usize {
        self.line + 1
    }
}

struct Parser<'a> {
    tokens: Tokens<'a>,
    /// Bytes of input, an upper bound for allocations.
    text_len: usize,
    joints: Vec<BvhJoint>,
    num_channels: usize,
}

/// What a joint under construction has seen so far (for duplicate/missing checks).
struct OpenJoint {
    index: usize,
    has_offset: bool,
    has_channels: bool,
}

fn err<T>(line: usize, kind: BvhErrorKind) -> Result<T, BvhError> {
    Err(BvhError { line, kind })
}

fn parse_value(line: usize, token: &str) -> Result<f64, BvhError> {
    match token.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => err(
            line,
            BvhErrorKind::NotFinite {
                token: token.to_owned(),
            },
        ),
        Err(_) => err(
            line,
            BvhErrorKind::NotANumber {
                token: token.to_owned(),
            },
        ),
    }
}

impl<'a> Parser<'a> {
    fn new(text: &'a str) -> Self {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        Self {
            tokens: Tokens::new(text),
            text_len: text.len(),
            joints: Vec::new(),
            num_channels: 0,
        }
    }

    fn parse(mut self) -> Result<Bvh, BvhError> {
        match self.tokens.next() {
            None => return err(1, BvhErrorKind::Empty),
            Some((_, "HIERARCHY")) => {}
            Some((line, found)) => return self.unexpected(line, "`HIERARCHY`", found),
        }
        loop {
            match self.next_or_end("`ROOT` or `MOTION`")? {
                (_, "ROOT") => self.parse_joint_tree()?,
                (line, "MOTION") if self.joints.is_empty() => {
                    return self.unexpected(line, "`ROOT`", "MOTION");
                }
                (_, "MOTION") => break,
                (line, found) => return self.unexpected(line, "`ROOT` or `MOTION`", found),
            }
        }
        self.parse_motion()
    }

    fn unexpected<T>(&self, line: usize, expected: &str, found: &str) -> Result<T, BvhError> {
        err(
            line,
            BvhErrorKind::UnexpectedToken {
                expected: expected.to_owned(),
                found: found.to_owned(),
            },
        )
    }

    fn next_or_end(&mut self, expected: &str) -> Result<(usize, &'a str), BvhError> {
        match self.tokens.next() {
            Some(t) => Ok(t),
            None => err(
                self.tokens.end_line(),
                BvhErrorKind::UnexpectedEnd {
                    expected: expected.to_owned(),
                },
            ),
        }
    }

    fn expect(&mut self, word: &str) -> Result<usize, BvhError> {
        let expected = format!("`{word}`");
        let (line, found) = self.next_or_end(&expected)?;
        if found == word {
            Ok(line)
        } else {
            self.unexpected(line, &expected, found)
        }
    }

    fn next_number(&mut self, what: &str) -> Result<f64, BvhError> {
        let (line, token) = self.next_or_end(what)?;
        parse_value(line, token)
    }

    fn next_vector(&mut self, what: &str) -> Result<Vector3<f64>, BvhError> {
        let x = self.next_number(what)?;
        let y = self.next_number(what)?;
        let z = self.next_number(what)?;
        Ok(Vector3::new(x, y, z))
    }

    fn next_count(&mut self, what: &'static str) -> Result<usize, BvhError> {
        let (line, token) = self.next_or_end(what)?;
        match token.parse::<usize>() {
            Ok(n) => Ok(n),
            Err(_) => err(
                line,
                BvhErrorKind::NotACount {
                    what,
                    token: token.to_owned(),
                },
            ),
        }
    }

    /// Adds a joint named by the next token and expects its `{`.
    fn open_joint(&mut self, parent: Option<usize>) -> Result<OpenJoint, BvhError> {
        let (line, name) = self.next_or_end("a joint name")?;
        if name == "{" {
            return self.unexpected(line, "a joint name", name);
        }
        if self.joints.iter().any(|j| j.name == name) {
            return err(
                line,
                BvhErrorKind::DuplicateJointName {
                    name: name.to_owned(),
                },
            );
        }
        self.expect("{")?;
        self.joints.push(BvhJoint {
            name: name.to_owned(),
            parent,
            offset: Vector3::zeros(),
            channels: Vec::new(),
            first_channel: self.num_channels,
            end_site: None,
        });
        Ok(OpenJoint {
            index: self.joints.len() - 1,
            has_offset: false,
            has_channels: false,
        })
    }

    /// Parses a `ROOT` and everything below it (the `ROOT` keyword has been read), with an explicit stack so
    /// that deep nesting cannot overflow the call stack.
    fn parse_joint_tree(&mut self) -> Result<(), BvhError> {
        let mut stack = vec![self.open_joint(None)?];
        while let Some(open) = stack.last_mut() {
            let index = open.index;
            let Some((line, token)) = self.tokens.next() else {
                let name = &self.joints[index].name;
                let expected = format!("`}}` to close joint `{name}`");
                return err(
                    self.tokens.end_line(),
                    BvhErrorKind::UnexpectedEnd { expected },
                );
            };
            let name = || self.joints[index].name.clone();
            let needs_offset_first = matches!(token, "JOINT" | "End" | "}");
            if needs_offset_first && !open.has_offset {
                return err(line, BvhErrorKind::MissingOffset { joint: name() });
            }
            match token {
                "OFFSET" => {
                    if open.has_offset {
                        return err(
                            line,
                            BvhErrorKind::DuplicateField {
                                joint: name(),
                                field: "OFFSET",
                            },
                        );
                    }
                    open.has_offset = true;
                    self.joints[index].offset = self.next_vector("three OFFSET values")?;
                }
                "CHANNELS" => {
                    if open.has_channels {
                        return err(
                            line,
                            BvhErrorKind::DuplicateField {
                                joint: name(),
                                field: "CHANNELS",
                            },
                        );
                    }
                    open.has_channels = true;
                    let count = self.next_count("the CHANNELS count")?;
                    // Grows as channel names are read, so the input length bounds the allocation.
                    let mut channels = Vec::with_capacity(count.min(6));
                    for _ in 0..count {
                        let (line, channel_name) = self.next_or_end("a channel name")?;
                        let Some(channel) = Channel::from_name(channel_name) else {
                            return err(
                                line,
                                BvhErrorKind::UnknownChannel {
                                    name: channel_name.to_owned(),
                                },
                            );
                        };
                        channels.push(channel);
                    }
                    self.num_channels += count;
                    self.joints[index].channels = channels;
                }
                "JOINT" => {
                    let child = self.open_joint(Some(index))?;
                    stack.push(child);
                }
                "End" => {
                    if self.joints[index].end_site.is_some() {
                        return err(
                            line,
                            BvhErrorKind::DuplicateField {
                                joint: name(),
                                field: "End Site",
                            },
                        );
                    }
                    self.expect("Site")?;
                    self.expect("{")?;
                    self.expect("OFFSET")?;
                    let offset = self.next_vector("three End Site OFFSET values")?;
                    self.expect("}")?;
                    self.joints[index].end_site = Some(offset);
                }
                "}" => {
                    stack.pop();
                }
                found => {
                    let expected = format!(
                        "`OFFSET`, `CHANNELS`, `JOINT`, `End Site` or `}}` in joint `{}`",
                        name()
                    );
                    return self.unexpected(line, &expected, found);
                }
            }
        }
        Ok(())
    }

    /// Parses `Frames:`, `Frame Time:` and the frame lines (the `MOTION` keyword has been read).
    fn parse_motion(mut self) -> Result<Bvh, BvhError> {
        self.expect("Frames:")?;
        let num_frames = self.next_count("the number of frames after `Frames:`")?;
        self.expect("Frame")?;
        self.expect("Time:")?;
        let (time_line, token) = self.next_or_end("the frame time in seconds")?;
        let frame_time_s = parse_value(time_line, token)?;
        if frame_time_s <= 0.0 {
            return err(
                time_line,
                BvhErrorKind::InvalidFrameTime {
                    token: token.to_owned(),
                },
            );
        }
        if let Some(word) = self.tokens.words.next() {
            return self.unexpected(time_line, "the end of the `Frame Time:` line", word);
        }

        let n = self.num_channels;
        // Every value takes at least two bytes ("0 "), so the input length bounds the allocation.
        let capacity = num_frames.saturating_mul(n).min(self.text_len / 2 + 1);
        let mut values = Vec::with_capacity(capacity);
        let mut frames_read = 0;
        let mut line_no = time_line;
        for line in self.tokens.lines {
            line_no += 1;
            let mut words = line.split_whitespace().peekable();
            if words.peek().is_none() {
                continue;
            }
            if frames_read == num_frames {
                return err(
                    line_no,
                    BvhErrorKind::ExtraFrames {
                        expected: num_frames,
                    },
                );
            }
            let mut found = 0;
            for word in words {
                found += 1;
                if found <= n {
                    values.push(parse_value(line_no, word)?);
                }
            }
            if found != n {
                return err(
                    line_no,
                    BvhErrorKind::WrongValueCount {
                        frame: frames_read,
                        expected: n,
                        found,
                    },
                );
            }
            frames_read += 1;
        }
        if frames_read < num_frames {
            return err(
                line_no + 1,
                BvhErrorKind::MissingFrames {
                    expected: num_frames,
                    found: frames_read,
                },
            );
        }
        Ok(Bvh {
            joints: self.joints,
            frame_time_s,
            num_channels: n,
            num_frames,
            values,
        })
    }
}
