//! Exact planar reachability without trigonometry on the hot path.
//!
//! The reachable region of a PHANToM-family arm in its own plane (horizontal reach `H`, height `y`) is the
//! image of the joint domain D (the θ2 range and the θ3 table, on the IK branch cos(θ2 − θ3) ≥ 0) under the
//! planar forward kinematics; its boundary is the image of D's boundary plus, where D reaches the branch
//! line, arcs of the circles `L = l1 + l2` and `L = |l1 − l2|`. A grid of square cells over the plane is
//! classified once: every cell that the boundary passes through, or that neighbours one, is marked
//! `BOUNDARY`; every other cell lies wholly on one side, decided by the exact test at its centre. A lookup
//! is then one array read, and only points in boundary cells pay for the exact inverse kinematics — so the
//! answer is exactly the exact test's everywhere.

use crate::PhantomDevice;

const OUTSIDE: u8 = 0;
const INSIDE: u8 = 1;
const BOUNDARY: u8 = 2;

/// Cell size of the classification grid, mm.
const CELL: f64 = 0.5;

/// The classified grid.
#[derive(Debug, Clone)]
pub(crate) struct PlanarReachGrid {
    y0: f64,
    nh: usize,
    ny: usize,
    class: Vec<u8>,
}

impl PlanarReachGrid {
    pub(crate) fn build(device: &PhantomDevice) -> Self {
        let reach = device.params().l1 + device.params().l2;
        let y0 = -reach - 2.0 * CELL;
        let nh = ((reach + 4.0 * CELL) / CELL).ceil() as usize;
        let ny = ((2.0 * reach + 4.0 * CELL) / CELL).ceil() as usize;
        let mut class = vec![u8::MAX; nh * ny];
        let mut mark = |h: f64, y: f64| {
            let i = (h / CELL).floor();
            let j = ((y - y0) / CELL).floor();
            if i < -1.0 || j < -1.0 {
                return;
            }
            // The cell and its eight neighbours: the polyline's chords may cut a corner of a cell next door.
            for dj in -1..=1i64 {
                for di in -1..=1i64 {
                    let (ci, cj) = (i as i64 + di, j as i64 + dj);
                    if ci >= 0 && cj >= 0 && (ci as usize) < nh && (cj as usize) < ny {
                        class[cj as usize * nh + ci as usize] = BOUNDARY;
                    }
                }
            }
        };
        // The image of the joint domain's boundary, sampled at steps of at most about CELL / 4 of arc.
        let (t2_lo, t2_hi) = device.params().limits.theta2_range();
        let step = 0.25 * CELL / reach;
        let edge = |a: (f64, f64), b: (f64, f64), mark: &mut dyn FnMut(f64, f64)| {
            let span = ((b.0 - a.0).abs().max((b.1 - a.1).abs()) / step).ceil().max(1.0) as usize;
            for k in 0..=span {
                let t = k as f64 / span as f64;
                let (h, y) = device.planar_forward(a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
                mark(h.abs(), y);
            }
        };
        for [a, b, min_a, min_b, max_a, max_b] in device.params().limits.pieces() {
            edge((a, min_a), (b, min_b), &mut mark);
            edge((a, max_a), (b, max_b), &mut mark);
        }
        for t2 in [t2_lo, t2_hi] {
            if let Some((lo, hi)) = device.params().limits.theta3_range(t2) {
                edge((t2, lo), (t2, hi), &mut mark);
            }
        }
        // The circles where the chain is stretched or folded (the IK branch line and the edge of reach).
        let inner = (device.params().l1 - device.params().l2).abs();
        for radius in [reach, inner] {
            let n = ((std::f64::consts::PI * radius / (0.25 * CELL)).ceil() as usize).max(8);
            for k in 0..=n {
                let phi = -std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * k as f64 / n as f64;
                mark(radius * phi.cos(), radius * phi.sin());
            }
        }
        // The H = 0 axis is where the yaw wraps around: keep it exact too.
        for j in 0..ny {
            mark(0.0, y0 + (j as f64 + 0.5) * CELL);
        }
        for j in 0..ny {
            for i in 0..nh {
                let c = &mut class[j * nh + i];
                if *c == u8::MAX {
                    let (h, y) = ((i as f64 + 0.5) * CELL, y0 + (j as f64 + 0.5) * CELL);
                    *c = if device.planar_reachable_exact(h, y) { INSIDE } else { OUTSIDE };
                }
            }
        }
        Self { y0, nh, ny, class }
    }

    /// `Some(answer)` when the point's cell is homogeneous, `None` when it is a boundary cell.
    #[inline]
    pub(crate) fn classify(&self, h: f64, y: f64) -> Option<bool> {
        let i = h * (1.0 / CELL);
        let j = (y - self.y0) * (1.0 / CELL);
        if !(i >= 0.0 && j >= 0.0) {
            return Some(false);
        }
        let (i, j) = (i as usize, j as usize);
        if i >= self.nh || j >= self.ny {
            return Some(false);
        }
        match self.class[j * self.nh + i] {
            INSIDE => Some(true),
            OUTSIDE => Some(false),
            _ => None,
        }
    }
}
