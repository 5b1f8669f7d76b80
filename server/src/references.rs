//! Reference motions for (robot, clip): retargeted once, cached on disk by the motions crate, kept in memory
//! here with their simulation track.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex, RwLock};

use anyhow::{Context, Result};
use ictrl_motions::retarget::{KinematicConfig, KinematicRetargeter, ReferenceMotion, RetargetReport, default_cache_dir, load_or_retarget};
use ictrl_motions::MotionLibrary;
use ictrl_robots::Robot;
use ictrl_sim::env::Track;

/// A reference with everything derived from it.
pub struct Loaded {
    pub reference: ReferenceMotion,
    pub report: RetargetReport,
    pub track: Arc<Track>,
}

/// Retargets on demand and remembers the results.
pub struct ReferenceStore {
    /// Replaced as a whole when the user adds or removes a clip.
    library: RwLock<Arc<MotionLibrary>>,
    cache_dir: PathBuf,
    retargeter: KinematicRetargeter,
    loaded: Mutex<HashMap<(String, String), Arc<Loaded>>>,
}

impl ReferenceStore {
    pub fn new(library: Arc<MotionLibrary>) -> Result<Self> {
        Ok(Self {
            library: RwLock::new(library),
            cache_dir: default_cache_dir().context("finding the cache directory")?,
            retargeter: KinematicRetargeter::new(KinematicConfig::default()),
            loaded: Mutex::new(HashMap::new()),
        })
    }

    /// The library as it is now (a snapshot: a clip added later is not in it).
    pub fn library(&self) -> Arc<MotionLibrary> {
        match self.library.read() {
            Ok(lib) => lib.clone(),
            Err(poisoned) => poisoned.into_inner().clone(),
        }
    }

    /// Puts `library` in place of the current one and forgets what was loaded for `changed` (a clip that was
    /// added or removed), on every robot.
    pub fn replace_library(&self, library: Arc<MotionLibrary>, changed: &str) {
        match self.library.write() {
            Ok(mut lib) => *lib = library,
            Err(poisoned) => *poisoned.into_inner() = library,
        }
        if let Ok(mut loaded) = self.loaded.lock() {
            loaded.retain(|(_, motion), _| motion != changed);
        }
    }

    /// The reference of `motion` on `robot` (retargeting it on first use; slow, so call off the async runtime).
    pub fn get(&self, robot: &Robot, motion: &str) -> Result<Arc<Loaded>> {
        let key = (robot.name().to_string(), motion.to_string());
        if let Some(hit) = self.loaded.lock().map_err(|_| anyhow::anyhow!("reference store poisoned"))?.get(&key) {
            return Ok(hit.clone());
        }
        let library = self.library();
        let (reference, report) = load_or_retarget(&self.cache_dir, robot, &library, motion, &self.retargeter)?;
        let track = Arc::new(Track::from_reference(robot, &reference)?);
        let loaded = Arc::new(Loaded { reference, report, track });
        self.loaded.lock().map_err(|_| anyhow::anyhow!("reference store poisoned"))?.insert(key, loaded.clone());
        Ok(loaded)
    }
}
