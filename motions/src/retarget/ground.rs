//! Root height: puts the retargeted feet on the ground, never under it.
//!
//! The solver runs with the root at the scaled human hips height. Per frame, the lowest collision point of each
//! foot then gives a vertical root offset `dz`:
//!
//! 1. frames where a foot is in contact (human contact flag): `dz = −(lowest point of the contact feet)`, so the
//!    lowest contact foot touches z = 0;
//! 2. frames with no contact (flight, swing of a hop): `dz` is interpolated linearly between the nearest contact
//!    frames (held at the clip ends); a clip without any contact gets one offset that puts its lowest foot
//!    point of the whole clip on the ground;
//! 3. `dz` is smoothed by a centred moving average of `2·half_window + 1` frames;
//! 4. per-frame lift: `dz = max(dz, −lowest foot point)`, so no foot is ever below z = 0.

/// Root z offsets `dz` (m) for per-frame lowest foot points `feet_min_z` (`[left, right]`, with the solver's
/// root) and contacts.
pub(crate) fn root_offsets(
    feet_min_z: &[[f64; 2]],
    contacts: &[[bool; 2]],
    half_window: usize,
) -> Vec<f64> {
    let n = feet_min_z.len();
    let raw: Vec<Option<f64>> = feet_min_z
        .iter()
        .zip(contacts)
        .map(|(z, c)| {
            let lowest = (0..2)
                .filter(|&f| c[f])
                .map(|f| z[f])
                .fold(f64::INFINITY, f64::min);
            lowest.is_finite().then_some(-lowest)
        })
        .collect();
    let mut dz = vec![0.0; n];
    let known: Vec<usize> = (0..n).filter(|&k| raw[k].is_some()).collect();
    if known.is_empty() {
        let lowest = feet_min_z
            .iter()
            .flatten()
            .copied()
            .fold(f64::INFINITY, f64::min);
        dz.iter_mut()
            .for_each(|d| *d = if lowest.is_finite() { -lowest } else { 0.0 });
    } else {
        let value = |k: usize| raw[k].unwrap_or(0.0);
        for pair in known.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            for (k, d) in dz.iter_mut().enumerate().take(b + 1).skip(a) {
                let t = (k - a) as f64 / (b - a) as f64;
                *d = value(a) + (value(b) - value(a)) * t;
            }
        }
        let (first, last) = (known[0], known[known.len() - 1]);
        dz[..first].iter_mut().for_each(|d| *d = value(first));
        dz[last..].iter_mut().for_each(|d| *d = value(last));
    }
    let smoothed: Vec<f64> = (0..n)
        .map(|k| {
            let (a, b) = (k.saturating_sub(half_window), (k + half_window).min(n - 1));
            dz[a..=b].iter().sum::<f64>() / (b - a + 1) as f64
        })
        .collect();
    smoothed
        .iter()
        .zip(feet_min_z)
        .map(|(d, z)| d.max(-z[0].min(z[1])))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contact_feet_touch_and_nothing_sinks() {
        // Frame 0: left contact at 0.05; frame 1: flight; frame 2: right contact at -0.02.
        let z = [[0.05, 0.3], [0.4, 0.4], [0.3, -0.02]];
        let c = [[true, false], [false, false], [false, true]];
        let dz = root_offsets(&z, &c, 0);
        assert!((dz[0] + 0.05).abs() < 1e-12);
        assert!((dz[1] + 0.015).abs() < 1e-12);
        assert!((dz[2] - 0.02).abs() < 1e-12);
        // No contact at all: the lowest point of the clip goes to 0.
        let dz = root_offsets(&z, &[[false, false]; 3], 0);
        assert!(dz.iter().all(|d| (d - 0.02).abs() < 1e-12));
        // Smoothing never sinks a foot.
        let dz = root_offsets(&z, &c, 1);
        for (d, zz) in dz.iter().zip(&z) {
            assert!(zz[0] + d >= 0.0 && zz[1] + d >= 0.0);
        }
    }
}
