//! The motion library: manifest loading, lookup, filters, text search, clip loading and its errors.

mod common;

use ictrl_motions::{LibraryError, MotionFilter, MotionLibrary, SelectError};
use std::path::PathBuf;

#[test]
fn lists_every_clip_sorted_by_id() {
    let library = common::library();
    let ids: Vec<&str> = library.list().iter().map(|e| e.id.as_str()).collect();
    assert_eq!(ids.len(), 39);
    assert!(ids.windows(2).all(|w| w[0] < w[1]), "{ids:?}");
    assert_eq!(ids[0], "cmu_01_01");
    let entry = library.get("cmu_07_01").expect("cmu_07_01");
    assert_eq!(
        (entry.file.as_str(), entry.category.as_str(), entry.frames),
        ("cmu/07_01.bvh", "walk", 317)
    );
    assert!(entry.stats.is_some() && !entry.texts.is_empty() && entry.tpose_frame0);
    assert!(library.get("cmu_99_99").is_none());
}

#[test]
fn category_and_tag_filters() {
    let library = common::library();
    assert_eq!(
        library.categories(),
        [
            "bend", "dance", "exercise", "jump", "navigate", "punch", "run", "walk"
        ]
    );
    let counts: Vec<usize> = library
        .categories()
        .iter()
        .map(|c| library.in_category(c).len())
        .collect();
    assert_eq!(counts, [1, 6, 1, 2, 1, 1, 10, 17]);
    let walks = library.in_category("walk");
    assert!(walks.iter().all(|e| e.category == "walk"));
    assert_eq!(library.in_category("WALK"), walks);
    assert!(library.in_category("swim").is_empty());

    let slow = library.with_tag("slow_pace");
    let slow_ids: Vec<&str> = slow.iter().map(|e| e.id.as_str()).collect();
    assert_eq!(
        slow_ids,
        [
            "cmu_05_01",
            "cmu_07_04",
            "cmu_07_05",
            "cmu_08_04",
            "cmu_08_11"
        ]
    );
    assert!(library.with_tag("slow").is_empty(), "tags match whole");
}

/// A listing's filters combine: search order is kept, category and tag narrow it, an unknown category is an
/// error that names the known ones.
#[test]
fn find_combines_search_category_tag_and_ownership() {
    let library = common::library();
    let ids = |f: MotionFilter<'_>| -> Vec<String> {
        library.find(&f).expect("a valid filter").iter().map(|e| e.id.clone()).collect()
    };
    assert_eq!(ids(MotionFilter::default()).len(), 39);
    let searched: Vec<String> = library.search("slow walk").iter().map(|h| h.entry.id.clone()).collect();
    let walks_only: Vec<String> =
        searched.iter().filter(|id| library.get(id).is_some_and(|e| e.category == "walk")).cloned().collect();
    assert_eq!(ids(MotionFilter { search: Some("slow walk"), category: Some("Walk"), ..Default::default() }), walks_only);
    for category in library.categories() {
        let expected: Vec<String> =
            library.with_tag("slow_pace").iter().filter(|e| e.category == category).map(|e| e.id.clone()).collect();
        assert_eq!(ids(MotionFilter { category: Some(category), tag: Some("SLOW_PACE"), ..Default::default() }), expected);
    }
    assert!(ids(MotionFilter { tag: Some("no_such_tag"), ..Default::default() }).is_empty());
    assert!(ids(MotionFilter { user: Some(true), ..Default::default() }).is_empty(), "no user clips here");
    assert_eq!(ids(MotionFilter { user: Some(false), ..Default::default() }).len(), 39);
    match library.find(&MotionFilter { category: Some("swim"), ..Default::default() }) {
        Err(SelectError::UnknownCategory { category, known }) => {
            assert_eq!(category, "swim");
            assert!(known.contains("walk") && known.contains("dance"), "{known}");
        }
        other => panic!("an unknown category is an error, got {other:?}"),
    }
}

#[test]
fn search_walk_returns_walk_clips_first() {
    let library = common::library();
    let hits = library.search("walk");
    let walks = library.in_category("walk").len();
    assert!(hits.len() > walks);
    assert!(
        hits[..walks].iter().all(|h| h.entry.category == "walk"),
        "{:?}",
        ids(&hits)
    );
    assert!(hits.iter().all(|h| h.matched_words == 1));
    // The navigation clip walks too, and no run clip is listed.
    assert!(hits.iter().any(|h| h.entry.id == "cmu_09_12"));
    assert!(hits.iter().all(|h| h.entry.category != "run"));
    // Case and punctuation do not matter.
    assert_eq!(ids(&library.search("  WALK!! ")), ids(&hits));
}

#[test]
fn search_ranks_by_matched_words_then_id() {
    let library = common::library();
    let hits = library.search("slow walk");
    let top: Vec<&str> = hits
        .iter()
        .take_while(|h| h.matched_words == 2)
        .map(|h| h.entry.id.as_str())
        .collect();
    assert_eq!(
        top,
        [
            "cmu_05_01",
            "cmu_07_04",
            "cmu_07_05",
            "cmu_08_04",
            "cmu_08_11"
        ]
    );
    assert!(hits.windows(2).all(|w| {
        w[0].matched_words > w[1].matched_words
            || (w[0].matched_words == w[1].matched_words && w[0].entry.id < w[1].entry.id)
    }));
    // Ids and CMU descriptions are searchable: `08 11` names cmu_08_11 (and every other clip with an 08 or 11).
    assert_eq!(library.search("cmu 08 11")[0].entry.id, "cmu_08_11");
    assert_eq!(
        ids(&library.search("pirouette")),
        ["cmu_05_02", "cmu_05_11"]
    );
    assert!(library.search("swimming").is_empty());
}

#[test]
fn a_whole_sentence_finds_its_clip_not_every_clip() {
    let library = common::library();
    let text = library.get("cmu_05_10").expect("clip").texts[0].clone();
    let hits = library.search(&text);
    assert_eq!(hits[0].entry.id, "cmu_05_10", "{text}");
    assert!(hits.len() < library.list().len() / 2, "'{text}' matched {} of {} clips", hits.len(), library.list().len());
    // Function words alone still search.
    assert!(!library.search("a person").is_empty());
}

#[test]
fn empty_query_returns_everything_in_id_order() {
    let library = common::library();
    for query in ["", "   ", "?!"] {
        let hits = library.search(query);
        assert_eq!(hits.len(), library.len());
        assert!(
            hits.iter()
                .zip(library.list())
                .all(|(h, e)| h.entry == e && h.matched_words == 0)
        );
    }
}

#[test]
fn load_clip_gives_60_fps_metres() {
    let library = common::library();
    let motion = library.load_clip("cmu_02_01").expect("load");
    assert_eq!(motion.fps(), 60.0);
    assert_eq!(motion.num_frames(), 172); // 343 motion frames at 120 fps span 342/120 s = 2.85 s
    assert_eq!(motion.num_joints(), 31);
}

#[test]
fn unknown_id_is_named() {
    let library = common::library();
    let err = library.load_clip("cmu_99_99").expect_err("unknown id");
    assert!(
        matches!(err, LibraryError::UnknownMotion { ref id, .. } if id == "cmu_99_99"),
        "{err}"
    );
    assert!(err.to_string().contains("cmu_99_99"), "{err}");
}

#[test]
fn missing_manifest_names_the_path() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("no-such-motions-dir");
    let err = MotionLibrary::load(&dir).expect_err("no manifest");
    assert!(matches!(err, LibraryError::ManifestMissing { .. }), "{err}");
    let expected = dir.join("manifest.json");
    assert!(
        err.to_string().contains(&expected.display().to_string()),
        "{err}"
    );
}

/// A scratch motions directory under the system temp dir (not in the repository), removed on drop.
struct ScratchDir(PathBuf);

impl ScratchDir {
    fn new(name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("ictrl-motions-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("create scratch dir");
        Self(dir)
    }
}

impl Drop for ScratchDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

const ONE_ENTRY: &str = r#"[{"id": "x_01", "file": "cmu/none.bvh", "category": "walk", "fps": 120.0, "frames": 3,
    "motion_frames": [1, 3], "duration_s": 0.025, "some_future_field": {"a": 1}}]"#;

#[test]
fn missing_bvh_file_names_the_path_and_unknown_fields_are_tolerated() {
    let scratch = ScratchDir::new("missing-bvh");
    std::fs::write(scratch.0.join("manifest.json"), ONE_ENTRY).expect("write manifest");
    let library = MotionLibrary::load(&scratch.0).expect("minimal manifest with an unknown field");
    let entry = library.get("x_01").expect("entry");
    assert!(entry.tags.is_empty() && entry.tpose_frame0 && entry.stats.is_none());
    let err = library.load_clip("x_01").expect_err("no BVH file");
    assert!(matches!(err, LibraryError::BvhMissing { .. }), "{err}");
    assert!(
        err.to_string()
            .contains(&scratch.0.join("cmu/none.bvh").display().to_string()),
        "{err}"
    );
}

#[test]
fn bvh_errors_name_file_and_line() {
    let scratch = ScratchDir::new("bad-bvh");
    std::fs::write(scratch.0.join("manifest.json"), ONE_ENTRY).expect("write manifest");
    std::fs::create_dir_all(scratch.0.join("cmu")).expect("mkdir");
    std::fs::write(scratch.0.join("cmu/none.bvh"), "HIERARCHY\nROOT Hips\n{\n").expect("write bvh");
    let library = MotionLibrary::load(&scratch.0).expect("manifest");
    let err = library.load_clip("x_01").expect_err("truncated BVH");
    let message = err.to_string();
    assert!(
        message.contains("none.bvh") && message.contains("line 4"),
        "{message}"
    );
}

#[test]
fn invalid_or_duplicate_manifest() {
    let scratch = ScratchDir::new("bad-manifest");
    std::fs::write(scratch.0.join("manifest.json"), "[{\"id\": 5}]").expect("write");
    let err = MotionLibrary::load(&scratch.0).expect_err("invalid");
    assert!(matches!(err, LibraryError::ManifestInvalid { .. }), "{err}");
    let twice = format!(
        "[{},{}]",
        &ONE_ENTRY[1..ONE_ENTRY.len() - 1],
        &ONE_ENTRY[1..ONE_ENTRY.len() - 1]
    );
    std::fs::write(scratch.0.join("manifest.json"), twice).expect("write");
    let err = MotionLibrary::load(&scratch.0).expect_err("duplicate");
    assert!(err.to_string().contains("x_01"), "{err}");
}

fn ids<'a>(hits: &[ictrl_motions::SearchHit<'a>]) -> Vec<&'a str> {
    hits.iter().map(|h| h.entry.id.as_str()).collect()
}

#[test]
fn a_motion_choice_selects_ids_or_says_why_not() {
    use ictrl_motions::{MotionChoice, SelectError};
    let library = common::library();
    assert_eq!(library.select(&MotionChoice::All).expect("all").len(), 39);
    let walks = library.select(&MotionChoice::Category("WALK".into())).expect("walks");
    assert!(walks.contains(&"cmu_07_01".to_string()) && walks.iter().all(|id| library.get(id).expect(id).category == "walk"));
    let two = vec!["cmu_07_01".to_string(), "cmu_01_01".to_string()];
    assert_eq!(library.select(&MotionChoice::Ids(two.clone())).expect("ids"), two, "as given");
    let err = library.select(&MotionChoice::Ids(vec!["cmu_07_01".into(), "cmu_99_99".into()])).expect_err("unknown");
    assert_eq!(err, SelectError::UnknownMotion("cmu_99_99".into()));
    let err = library.select(&MotionChoice::Category("flying".into())).expect_err("no such category");
    assert!(err.to_string().contains("'flying'") && err.to_string().contains("walk"), "{err}");
    assert_eq!(library.select(&MotionChoice::Ids(Vec::new())), Err(SelectError::Empty));
}
