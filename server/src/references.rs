//! Reference motions for (robot, clip): retargeted once, cached on disk by the motions crate, kept in memory
//! here with their simulation track.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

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
    library: Arc<MotionLibrary>,
    cache_dir: PathBuf,
    retargeter: KinematicRetargeter,
    loaded: Mutex<HashMap<(String, String), Arc<Loaded>>>,
}

impl ReferenceStore {
    pub fn new(library: Arc<MotionLibrary>) -> Result<Self> {
        Ok(Self {
            library,
            cache_dir: default_cache_dir().context("finding the cache directory")?,
            retargeter: KinematicRetargeter::new(KinematicConfig::default()),
            loaded: Mutex::new(HashMap::new()),
        })
    }

    pub fn library(&self) -> &MotionLibrary {
        &self.library
    }

    /// The reference of `motion` on `robot` (retargeting it on first use; slow, so call off the async runtime).
    pub fn get(&self, robot: &Robot, motion: &str) -> Result<Arc<Loaded>> {
        let key = (robot.name().to_string(), motion.to_string());
        if let Some(hit) = self.loaded.lock().map_err(|_| anyhow::anyhow!("reference store poisoned"))?.get(&key) {
            return Ok(hit.clone());
        }
        let (reference, report) = load_or_retarget(&self.cache_dir, robot, &self.library, motion, &self.retargeter)?;
        let track = Arc::new(Track::from_reference(robot, &reference)?);
        let loaded = Arc::new(Loaded { reference, report, track });
        self.loaded.lock().map_err(|_| anyhow::anyhow!("reference store poisoned"))?.insert(key, loaded.clone());
        Ok(loaded)
    }
}
