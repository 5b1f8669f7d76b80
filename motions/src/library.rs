//! [`MotionLibrary`]: the clips listed in `manifest.json`, with lookup, filters, text search and clip loading.

use crate::bvh::{Bvh, BvhError};
use crate::human::{DEFAULT_TARGET_FPS, HumanMotion, HumanMotionConfig, HumanMotionError};
use crate::manifest::MotionEntry;
use ictrl_robots::DataDir;
use std::io;
use std::path::{Path, PathBuf};

/// File name of the manifest inside the motions directory.
pub const MANIFEST_FILE_NAME: &str = "manifest.json";

/// Why the library or one of its clips could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum LibraryError {
    #[error("motion manifest not found: looked for {}", path.display())]
    ManifestMissing { path: PathBuf },
    #[error("cannot read motion manifest {}: {source}", path.display())]
    ManifestRead { path: PathBuf, source: io::Error },
    #[error("invalid motion manifest {}: {source}", path.display())]
    ManifestInvalid {
        path: PathBuf,
        source: serde_json::Error,
    },
    #[error("motion manifest {} lists id `{id}` twice (or a shipped clip has that id)", path.display())]
    DuplicateId { path: PathBuf, id: String },
    #[error("unknown motion id `{id}` (the library has {available} clips)")]
    UnknownMotion { id: String, available: usize },
    #[error("BVH file of motion `{id}` not found: {}", path.display())]
    BvhMissing { id: String, path: PathBuf },
    #[error("cannot read BVH file {}: {source}", path.display())]
    BvhRead { path: PathBuf, source: io::Error },
    #[error("in {}: {source}", path.display())]
    Bvh { path: PathBuf, source: BvhError },
    #[error("cannot convert motion `{id}`: {source}")]
    Human {
        id: String,
        source: HumanMotionError,
    },
}

/// A search result: a clip and how many distinct query words it matched.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchHit<'a> {
    pub entry: &'a MotionEntry,
    /// Number of distinct query words found in the clip's texts, CMU description, id or tags.
    pub matched_words: usize,
}

/// The motion clips of one motions directory (`manifest.json` plus the BVH files it names), and optionally the
/// user's own clips from a second directory of the same layout (see [`crate::user`]).
#[derive(Debug, Clone)]
pub struct MotionLibrary {
    dir: PathBuf,
    user_dir: Option<PathBuf>,
    /// Sorted by id.
    entries: Vec<MotionEntry>,
    /// Per entry: the sorted, de-duplicated lower-case words of its searchable text.
    search_words: Vec<Vec<String>>,
}

/// Reads one manifest; `Ok(None)` when the file does not exist.
fn read_manifest(path: &Path) -> Result<Option<Vec<MotionEntry>>, LibraryError> {
    let text = match std::fs::read_to_string(path) {
        Ok(text) => text,
        Err(source) if source.kind() == io::ErrorKind::NotFound => return Ok(None),
        Err(source) => return Err(LibraryError::ManifestRead { path: path.to_path_buf(), source }),
    };
    serde_json::from_str(&text)
        .map(Some)
        .map_err(|source| LibraryError::ManifestInvalid { path: path.to_path_buf(), source })
}

/// Lower-case words of `text`: maximal runs of letters and digits (`normal_pace` gives `normal`, `pace`).
fn words(text: &str) -> impl Iterator<Item = String> + '_ {
    text.split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty())
        .map(str::to_lowercase)
}

/// Whether `query_word` occurs in `doc_words` (sorted): as a whole word, or, for query words of three or
/// more characters, as the start of a word (`walk` matches `walks`, `walking`).
fn contains_word(doc_words: &[String], query_word: &str) -> bool {
    let start = doc_words.partition_point(|w| w.as_str() < query_word);
    doc_words.get(start).is_some_and(|w| {
        w == query_word || (query_word.chars().count() >= 3 && w.starts_with(query_word))
    })
}

/// Function words ignored by [`MotionLibrary::search`] when a query has other words.
const STOP_WORDS: &[&str] = &[
    "a", "an", "the", "and", "or", "of", "in", "on", "at", "to", "with", "then", "is", "are", "his", "her", "their",
    "its", "by", "for", "from", "into", "as", "while", "person", "someone",
];

/// A set of clips as a user names it (the CLI's `--motions/--category/--all`, the jobs API's `motions`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum MotionChoice {
    All,
    Category(String),
    Ids(Vec<String>),
}

/// What a listing of the library asks for ([`MotionLibrary::find`]); every field optional.
#[derive(Debug, Clone, Copy, Default)]
pub struct MotionFilter<'a> {
    /// Free text, matched as [`MotionLibrary::search`] does.
    pub search: Option<&'a str>,
    pub category: Option<&'a str>,
    pub tag: Option<&'a str>,
    /// Only the user's own clips (`true`) or only shipped ones (`false`).
    pub user: Option<bool>,
}

/// Why a [`MotionChoice`] names no clips.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SelectError {
    #[error("unknown motion '{0}'")]
    UnknownMotion(String),
    #[error("no motions in category '{category}' (known: {known})")]
    UnknownCategory { category: String, known: String },
    #[error("no motions selected")]
    Empty,
}

impl MotionLibrary {
    /// Reads `motions_dir/manifest.json`. The BVH files are read only by [`MotionLibrary::load_clip`].
    pub fn load(motions_dir: &Path) -> Result<Self, LibraryError> {
        Self::load_with_user(motions_dir, None)
    }

    /// The shipped clips of `data` and the user's clips of its user motions folder, if it names one.
    pub fn from_data(data: &DataDir) -> Result<Self, LibraryError> {
        Self::load_with_user(&data.motions_dir(), data.user_motions_dir())
    }

    /// Reads `motions_dir/manifest.json` and, when given, `user_dir/manifest.json` (a missing user folder or
    /// manifest is an empty one). User clips are marked [`MotionEntry::user`]; an id in both is an error.
    pub fn load_with_user(motions_dir: &Path, user_dir: Option<&Path>) -> Result<Self, LibraryError> {
        let path = motions_dir.join(MANIFEST_FILE_NAME);
        let mut entries = read_manifest(&path)?.ok_or(LibraryError::ManifestMissing { path: path.clone() })?;
        for e in &mut entries {
            e.user = false;
        }
        if let Some(user_dir) = user_dir {
            let user_path = user_dir.join(MANIFEST_FILE_NAME);
            for mut e in read_manifest(&user_path)?.unwrap_or_default() {
                e.user = true;
                entries.push(e);
            }
        }
        entries.sort_by(|a, b| a.id.cmp(&b.id));
        if let Some(pair) = entries.windows(2).find(|pair| pair[0].id == pair[1].id) {
            let path = match user_dir {
                Some(user_dir) if pair[0].user || pair[1].user => user_dir.join(MANIFEST_FILE_NAME),
                _ => path,
            };
            return Err(LibraryError::DuplicateId {
                path,
                id: pair[0].id.clone(),
            });
        }
        let search_words = entries
            .iter()
            .map(|e| {
                let fields = e
                    .texts
                    .iter()
                    .chain(&e.tags)
                    .chain([&e.cmu_description, &e.id]);
                let mut w: Vec<String> = fields.flat_map(|f| words(f)).collect();
                w.sort();
                w.dedup();
                w
            })
            .collect();
        Ok(Self {
            dir: motions_dir.to_path_buf(),
            user_dir: user_dir.map(Path::to_path_buf),
            entries,
            search_words,
        })
    }

    /// The motions directory this library was loaded from.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The user motions folder, if the library has one (it need not exist yet).
    pub fn user_dir(&self) -> Option<&Path> {
        self.user_dir.as_deref()
    }

    /// All clips, sorted by id.
    pub fn list(&self) -> &[MotionEntry] {
        &self.entries
    }

    /// Number of clips.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether the manifest lists no clip.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The clip with this exact id.
    pub fn get(&self, id: &str) -> Option<&MotionEntry> {
        let index = self
            .entries
            .binary_search_by(|e| e.id.as_str().cmp(id))
            .ok()?;
        self.entries.get(index)
    }

    /// The distinct categories, sorted.
    pub fn categories(&self) -> Vec<&str> {
        let mut categories: Vec<&str> = self.entries.iter().map(|e| e.category.as_str()).collect();
        categories.sort_unstable();
        categories.dedup();
        categories
    }

    /// The ids a [`MotionChoice`] stands for, in library order for `All` and categories, as given for `Ids`.
    pub fn select(&self, choice: &MotionChoice) -> Result<Vec<String>, SelectError> {
        let ids: Vec<String> = match choice {
            MotionChoice::All => self.entries.iter().map(|e| e.id.clone()).collect(),
            MotionChoice::Category(c) => {
                let ids: Vec<String> = self.in_category(c).iter().map(|e| e.id.clone()).collect();
                if ids.is_empty() {
                    return Err(SelectError::UnknownCategory {
                        category: c.clone(),
                        known: self.categories().join(", "),
                    });
                }
                ids
            }
            MotionChoice::Ids(ids) => {
                if let Some(id) = ids.iter().find(|id| self.get(id).is_none()) {
                    return Err(SelectError::UnknownMotion(id.clone()));
                }
                ids.clone()
            }
        };
        if ids.is_empty() {
            return Err(SelectError::Empty);
        }
        Ok(ids)
    }

    /// The clips a listing asks for: those matching `filter.search` ([`search`](Self::search) order, else id
    /// order) that are in `filter.category` and carry `filter.tag` (both ASCII case-insensitive) and are, or
    /// are not, the user's own (`filter.user`). An unknown category is an error; an unknown tag lists nothing.
    pub fn find(&self, filter: &MotionFilter<'_>) -> Result<Vec<&MotionEntry>, SelectError> {
        if let Some(c) = filter.category
            && !self.categories().iter().any(|k| k.eq_ignore_ascii_case(c))
        {
            return Err(SelectError::UnknownCategory { category: c.to_string(), known: self.categories().join(", ") });
        }
        let entries: Vec<&MotionEntry> = match filter.search {
            Some(q) => self.search(q).into_iter().map(|h| h.entry).collect(),
            None => self.entries.iter().collect(),
        };
        Ok(entries
            .into_iter()
            .filter(|e| filter.category.is_none_or(|c| e.category.eq_ignore_ascii_case(c)))
            .filter(|e| filter.tag.is_none_or(|t| e.tags.iter().any(|x| x.eq_ignore_ascii_case(t))))
            .filter(|e| filter.user.is_none_or(|u| e.user == u))
            .collect())
    }

    /// Clips whose category is `category` (ASCII case-insensitive), sorted by id.
    pub fn in_category(&self, category: &str) -> Vec<&MotionEntry> {
        self.entries
            .iter()
            .filter(|e| e.category.eq_ignore_ascii_case(category))
            .collect()
    }

    /// Clips that carry `tag` (ASCII case-insensitive, whole tag), sorted by id.
    pub fn with_tag(&self, tag: &str) -> Vec<&MotionEntry> {
        self.entries
            .iter()
            .filter(|e| e.tags.iter().any(|t| t.eq_ignore_ascii_case(tag)))
            .collect()
    }

    /// Clips matching a free-text query, best first.
    ///
    /// The query and each clip's texts, CMU description, id and tags are split into lower-case words. A clip's
    /// score is the number of distinct query words it contains (a query word of three or more characters also
    /// matches words it begins: `walk` finds `walks`). Clips matching no word are left out; ties are in id
    /// order. A query without words returns every clip (score 0), in id order.
    pub fn search(&self, query: &str) -> Vec<SearchHit<'_>> {
        let all: Vec<String> = words(query).collect();
        // Words like "a" or "and" match every description; they count only when the query has nothing else.
        let content: Vec<String> = all.iter().filter(|w| !STOP_WORDS.contains(&w.as_str())).cloned().collect();
        let mut query_words = if content.is_empty() { all } else { content };
        query_words.sort();
        query_words.dedup();
        // One or two words: any match lists a clip. A longer query (a sentence) lists clips that match at
        // least half of its words, so that "forward" alone does not list every walk.
        let min_matched = if query_words.len() >= 3 { query_words.len().div_ceil(2) } else { 1 };
        let mut hits: Vec<SearchHit<'_>> = self
            .entries
            .iter()
            .zip(&self.search_words)
            .map(|(entry, doc)| SearchHit {
                entry,
                matched_words: query_words.iter().filter(|q| contains_word(doc, q)).count(),
            })
            .filter(|hit| query_words.is_empty() || hit.matched_words >= min_matched)
            .collect();
        // Stable: equal scores keep id order.
        hits.sort_by_key(|hit| std::cmp::Reverse(hit.matched_words));
        hits
    }

    /// Path of the clip's BVH file (`motions_dir/<file>`, or `user_dir/<file>` for a user's clip).
    pub fn bvh_path(&self, id: &str) -> Result<PathBuf, LibraryError> {
        let entry = self.entry(id)?;
        let dir = match (&self.user_dir, entry.user) {
            (Some(user_dir), true) => user_dir,
            _ => &self.dir,
        };
        Ok(dir.join(&entry.file))
    }

    /// How the clip's BVH becomes a [`HumanMotion`] at `target_fps` (`None`: the file's rate): its recorded
    /// [`crate::ImportSettings`] for a user's clip, else the CMU conversion, skipping frame 0 when the manifest
    /// marks it as the T-pose (`tpose_frame0`).
    pub fn clip_config(&self, id: &str, target_fps: Option<f64>) -> Result<HumanMotionConfig, LibraryError> {
        let entry = self.entry(id)?;
        Ok(match &entry.import {
            Some(settings) => settings.config(target_fps),
            None => HumanMotionConfig {
                skip_first_frame: entry.tpose_frame0,
                target_fps,
                ..HumanMotionConfig::default()
            },
        })
    }

    /// Reads and parses the clip's BVH file, unconverted.
    pub fn load_bvh(&self, id: &str) -> Result<Bvh, LibraryError> {
        let path = self.bvh_path(id)?;
        let text = std::fs::read_to_string(&path).map_err(|source| match source.kind() {
            io::ErrorKind::NotFound => LibraryError::BvhMissing {
                id: id.to_owned(),
                path: path.clone(),
            },
            _ => LibraryError::BvhRead {
                path: path.clone(),
                source,
            },
        })?;
        Bvh::parse(&text).map_err(|source| LibraryError::Bvh { path, source })
    }

    /// Loads the clip as a [`HumanMotion`] at 60 fps in metres and robot axes ([`MotionLibrary::clip_config`]).
    pub fn load_clip(&self, id: &str) -> Result<HumanMotion, LibraryError> {
        self.load_clip_with(id, &self.clip_config(id, Some(DEFAULT_TARGET_FPS))?)
    }

    /// Loads the clip as a [`HumanMotion`] with an explicit conversion config (used as given, including
    /// `skip_first_frame`).
    pub fn load_clip_with(
        &self,
        id: &str,
        config: &HumanMotionConfig,
    ) -> Result<HumanMotion, LibraryError> {
        let bvh = self.load_bvh(id)?;
        HumanMotion::from_bvh(&bvh, config).map_err(|source| LibraryError::Human {
            id: id.to_owned(),
            source,
        })
    }

    fn entry(&self, id: &str) -> Result<&MotionEntry, LibraryError> {
        self.get(id).ok_or_else(|| LibraryError::UnknownMotion {
            id: id.to_owned(),
            available: self.entries.len(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_split_on_punctuation_and_lowercase() {
        let w: Vec<String> = words("Slow walk/stride, normal_pace CMU_07").collect();
        assert_eq!(w, ["slow", "walk", "stride", "normal", "pace", "cmu", "07"]);
    }

    #[test]
    fn prefix_match_only_for_longer_query_words() {
        let doc: Vec<String> = ["a", "walks", "person"].map(String::from).to_vec();
        let mut doc = doc;
        doc.sort();
        assert!(contains_word(&doc, "walk"));
        assert!(contains_word(&doc, "walks"));
        assert!(contains_word(&doc, "a"));
        assert!(!contains_word(&doc, "p"));
        assert!(!contains_word(&doc, "walker"));
    }
}
