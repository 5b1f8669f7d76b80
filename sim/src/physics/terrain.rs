//! The ground: flat, or rough (a heightfield).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};

/// Ground the robot stands on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Terrain {
    /// The plane z = 0.
    Flat,
    /// A heightfield of square cells with heights drawn uniformly from `[0, amplitude_m]` (so the lowest
    /// ground is z = 0), 20 m × 20 m around the origin.
    Rough {
        /// Height range of the bumps (m). Default 0.02.
        amplitude_m: f64,
        /// Cell edge (m). Default 0.1.
        cell_m: f64,
        seed: u64,
    },
}

impl Terrain {
    /// The default rough terrain.
    pub fn rough(seed: u64) -> Self {
        Terrain::Rough { amplitude_m: 0.02, cell_m: 0.1, seed }
    }

    /// Highest ground point (m).
    pub fn max_height_m(&self) -> f64 {
        match self {
            Terrain::Flat => 0.0,
            Terrain::Rough { amplitude_m, .. } => *amplitude_m,
        }
    }

    /// Inserts the ground into `world` and returns its collider.
    pub fn insert(&self, world: &mut PhysicsWorld, friction: f32) -> ColliderHandle {
        let ground = world.bodies.insert(RigidBodyBuilder::fixed().build());
        let collider = match self {
            Terrain::Flat => ColliderBuilder::halfspace(rapier3d::na::Unit::new_unchecked(Vector::Z)),
            Terrain::Rough { amplitude_m, cell_m, seed } => {
                let size_m = 20.0f64;
                let n = ((size_m / cell_m).round() as usize).max(2);
                let mut rng = ChaCha8Rng::seed_from_u64(*seed);
                let heights: Vec<f32> = (0..(n + 1) * (n + 1)).map(|_| rng.random_range(0.0..=*amplitude_m) as f32).collect();
                // rapier heightfields are Y-up: rotate so their up is our Z.
                let heights = rapier3d::parry::utils::Array2::new(n + 1, n + 1, heights);
                let hf = SharedShape::heightfield(heights, Vector::new(size_m as f32, 1.0, size_m as f32));
                ColliderBuilder::new(hf).rotation(Vector::new(std::f32::consts::FRAC_PI_2, 0.0, 0.0))
            }
        };
        world.colliders.insert_with_parent(collider.friction(friction).build(), ground, &mut world.bodies)
    }
}
