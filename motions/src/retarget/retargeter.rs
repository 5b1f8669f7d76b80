//! [`Retargeter`]: the one interface of every human-to-robot retargeter (docs/DESIGN.md §11): the kinematic
//! optimisation ([`KinematicRetargeter`](crate::retarget::KinematicRetargeter), the default) and, later, a
//! learned ImitationNet-style model.

use ictrl_robots::Robot;

use crate::human::HumanMotion;
use crate::retarget::error::Result;
use crate::retarget::reference::ReferenceMotion;

/// Maps a human motion onto a robot.
pub trait Retargeter {
    /// Short stable name, e.g. `kinematic`.
    fn id(&self) -> &str;

    /// Changes whenever the output for the same input may change (algorithm revision and settings); part of
    /// the cache key.
    fn version(&self) -> String;

    /// Retargets `human` onto `robot`. The result's `motion_id` is empty; callers that know the clip id set it
    /// ([`retarget_with_report`](crate::retarget::retarget_with_report) and the cache do).
    fn retarget(&self, robot: &Robot, human: &HumanMotion) -> Result<ReferenceMotion>;

    /// `<id>/<version>`, as stored in [`ReferenceMotion::retargeter`].
    fn tag(&self) -> String {
        format!("{}/{}", self.id(), self.version())
    }
}
