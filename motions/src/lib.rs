//! Human motion for I-CTRL: CMU BVH clips, the motion library, and their conversion to the robots' world.
//!
//! What lives where:
//!
//! * [`bvh`]: the BVH file format. [`Bvh::parse`] reads the hierarchy and the raw channel values
//!   (file units, degrees, the file's axes); every error is a [`BvhError`] with its line number.
//! * [`human`]: [`HumanMotion`], a clip in metres and the robots' Z-up, X-forward world, with the T-pose frame 0
//!   skipped, resampled (60 fps by default) and forward kinematics giving every joint's world position and
//!   orientation per frame.
//! * [`import`]: reading a BVH from another source: its skeleton naming, up axis, length unit and T-pose
//!   frame, detected ([`import::detect`]) into [`ImportSettings`].
//! * [`manifest`]: [`MotionEntry`], one clip's record in `manifest.json` (category, tags, texts, frame counts).
//! * [`library`]: [`MotionLibrary`], the clips of a motions directory: lookup by id, category and tag filters,
//!   text search and [`MotionLibrary::load_clip`].
//! * [`user`]: the user's own clips in a folder beside the shipped data: [`user::add`], [`user::remove`].
//! * [`retarget`]: human motion → robot [`ReferenceMotion`] ([`KinematicRetargeter`] behind the [`Retargeter`]
//!   trait), its [`RetargetReport`] and the disk cache ([`load_or_retarget`]).
//!
//! The data and its conventions (CMU skeleton, 1 unit = 0.056444 m, Y-up, frame 0 T-pose) are described in
//! `motions/README.md` next to the data. The data used in this project was obtained from mocap.cs.cmu.edu.
//! The database was created with funding from NSF EIA-0196217.

pub mod bvh;
pub mod human;
pub mod import;
pub mod library;
pub mod manifest;
pub mod retarget;
pub mod user;

pub use bvh::{Bvh, BvhError, BvhErrorKind, BvhJoint, Channel};
pub use human::{
    CMU_UNIT_M, DEFAULT_TARGET_FPS, FileAxes, HumanFrame, HumanMotion, HumanMotionConfig, HumanMotionError,
    SignedAxis,
};
pub use import::{ImportError, ImportOptions, ImportReport, ImportSettings};
pub use library::{LibraryError, MANIFEST_FILE_NAME, MotionChoice, MotionFilter, MotionLibrary, SearchHit, SelectError};
pub use manifest::{MotionEntry, MotionStats};
pub use retarget::{
    KinematicRetargeter, ReferenceMotion, RetargetError, RetargetReport, Retargeter, load_or_retarget,
};
