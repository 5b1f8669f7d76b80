mod common;
use ictrl_motions::retarget::{KinematicRetargeter, Retargeter, RetargetMap};
use ictrl_robots::{DataDir, Robot};
#[test]
fn explore() {
    let data = DataDir::resolve(None).unwrap();
    let lib = common::library();
    for name in ["atlas", "g1", "h1"] {
        let robot = Robot::load(&data, name).unwrap();
        let (mut single, mut ns, mut double, mut nd) = (0.0, 0, 0.0, 0);
        for clip in ["cmu_07_01", "cmu_02_05", "cmu_13_29", "cmu_08_01"] {
            let human = lib.load_clip(clip).unwrap();
            let r = KinematicRetargeter::default().retarget(&robot, &human).unwrap();
            let map = RetargetMap::new(&robot, &human).unwrap();
            for f in &r.frames {
                let poses = robot.model.forward_kinematics(&f.root_pose_world(), &f.q_ref_rad);
                let low = map.feet_min_z(&poses);
                match f.contacts { [true, true] => { double += low[0] + low[1]; nd += 2; } [true, false] => { single += low[0]; ns += 1; } [false, true] => { single += low[1]; ns += 1; } _ => {} }
            }
        }
        println!("{name}: single-support contact height {:.1} mm ({ns}), double-support {:.1} mm ({nd})", single / ns as f64 * 1e3, double / nd as f64 * 1e3);
    }
}
