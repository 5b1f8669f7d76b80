use ictrl_robots::{DataDir, Robot, Geometry};
use nalgebra::{Isometry3, Point3, Vector3};
#[test]
fn explore() {
    let data = DataDir::resolve(None).unwrap();
    for name in ["bruce", "h1", "g1", "atlas", "jvrc1"] {
        let robot = Robot::load(&data, name).unwrap();
        let q = vec![0.0; robot.dof()];
        let poses = robot.model.forward_kinematics(&Isometry3::identity(), &q);
        println!("=== {name} scale {}", robot.config.scale);
        for (link, pose) in robot.model.links.iter().zip(&poses) {
            if link.collisions.is_empty() { continue; }
            let mut lo = Vector3::repeat(f64::INFINITY); let mut hi = -lo;
            for c in &link.collisions {
                let p = pose * c.origin;
                let pts: Vec<Point3<f64>> = match &c.geometry {
                    Geometry::Points(v) => v.iter().map(|x| p * x).collect(),
                    Geometry::Box { half_extents: h } => { let mut v = vec![]; for sx in [-1.,1.] { for sy in [-1.,1.] { for sz in [-1.,1.] { v.push(p * Point3::new(sx*h.x, sy*h.y, sz*h.z)); }}} v }
                    Geometry::Sphere { radius } => vec![p * Point3::new(*radius,0.,0.), p*Point3::new(-radius,0.,0.), p*Point3::new(0.,0.,*radius), p*Point3::new(0.,0.,-radius)],
                    Geometry::Cylinder { radius, half_length } | Geometry::Capsule { radius, half_length } => { let mut v = vec![]; for s in [-1., 1.] { for (a,b) in [(1.,0.),(-1.,0.),(0.,1.),(0.,-1.)] { v.push(p * Point3::new(a*radius, b*radius, s*half_length)); } } v }
                };
                for x in pts { lo = lo.inf(&x.coords); hi = hi.sup(&x.coords); }
            }
            let r = pose.rotation.to_rotation_matrix();
            let o = pose.translation.vector;
            println!("{:28} o [{:6.3} {:6.3} {:6.3}] bbox x[{:6.3},{:6.3}] y[{:6.3},{:6.3}] z[{:6.3},{:6.3}] rot x{:?} z{:?} parent {:?}", link.name, o.x,o.y,o.z, lo.x,hi.x,lo.y,hi.y,lo.z,hi.z,
              r.matrix().column(0).iter().map(|v| (v*100.).round()/100.).collect::<Vec<_>>(), r.matrix().column(2).iter().map(|v| (v*100.).round()/100.).collect::<Vec<_>>(), link.parent.map(|p| robot.model.links[p].name.clone()));
        }
        for j in &robot.model.joints { print!("{} [{:.2},{:.2}] ", j.name, j.lower_rad, j.upper_rad); } println!();
    }
}
