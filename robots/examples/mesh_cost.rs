//! What reading the shipped robots' collision meshes costs, side by side in one run:
//! `cargo run --release -p ictrl-robots --example mesh_cost [REPS]` times `read_stl_vertices` and
//! `stl_io::read_stl` (+ its indexing) over every STL file of the data directory, and `Robot::load` of the five
//! robots. Prints milliseconds per pass over all files (median of REPS, default 20).

use std::time::Instant;

use ictrl_robots::{DataDir, Robot, read_stl_vertices, robot_names};

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

fn main() {
    let reps: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(20);
    let data = DataDir::resolve(None).expect("data directory");
    let mut files = Vec::new();
    let mut stack = vec![data.robots_dir()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).expect("dir").flatten() {
            let path = entry.path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("stl")) {
                files.push(path);
            }
        }
    }
    let (mut ours, mut theirs, mut loads) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..reps {
        let t = Instant::now();
        for f in &files {
            read_stl_vertices(f, [1.0; 3]).expect("read");
        }
        ours.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        for f in &files {
            stl_io::read_stl(&mut std::fs::File::open(f).expect("open")).expect("stl_io");
        }
        theirs.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        for name in robot_names() {
            Robot::load(&data, name).expect("load");
        }
        loads.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let (a, b) = (median(ours), median(theirs));
    println!(
        "{} STL files: read_stl_vertices {a:.1} ms, stl_io::read_stl {b:.1} ms per pass ({:.2}x); Robot::load of the \
         five robots {:.1} ms (median of {reps})",
        files.len(),
        b / a,
        median(loads)
    );
}
