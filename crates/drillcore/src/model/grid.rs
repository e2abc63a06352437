//! The output grid of a run, t_k = min(k dt, t_end) for k = 0, 1, …, ⌊t_end / dt⌋ (with t_end
//! appended when it is not on the grid), computed on the fly: a run reads its output times by
//! index and stores none of them ([`output_times`](super::output_times) collects them).

use crate::integrate::OutputTimes;

/// The output grid 0, dt, 2 dt, … ≤ t_end, then t_end if the grid misses it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutputGrid {
    t_end: f64,
    dt: f64,
    /// Index of the last grid point k dt (saturating for a grid too long to count).
    last: usize,
    /// Whether t_end follows the last grid point.
    appended: bool,
}

impl OutputGrid {
    /// The grid of a run to `t_end` (> 0) with outputs every `dt` (> 0) seconds.
    pub fn new(t_end: f64, dt: f64) -> Self {
        let last = (t_end / dt + 1e-9).floor() as usize;
        let mut grid = Self {
            t_end,
            dt,
            last,
            appended: false,
        };
        grid.appended = t_end - grid.at(last) > 1e-9 * dt;
        grid
    }

    /// Time `k`: min(k dt, t_end) on the grid, t_end after it.
    pub fn at(&self, k: usize) -> f64 {
        if k > self.last {
            self.t_end
        } else {
            (k as f64 * self.dt).min(self.t_end)
        }
    }

    /// Number of output times.
    pub fn len(&self) -> usize {
        self.last
            .saturating_add(1)
            .saturating_add(usize::from(self.appended))
    }

    /// Whether the grid is empty (never: t = 0 is on it).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The index of the first time after `t`, searching from `from` (times are
    /// non-decreasing): the end of the outputs of a segment that stops at `t`.
    pub fn after(&self, from: usize, t: f64) -> usize {
        let (mut lo, mut hi) = (from, self.len());
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if self.at(mid) <= t {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        lo
    }

    /// The times with indices `from..to`.
    pub fn slice(&self, from: usize, to: usize) -> GridSlice<'_> {
        GridSlice {
            grid: self,
            from,
            len: to.saturating_sub(from),
        }
    }

    /// Every time, in order.
    pub fn iter(&self) -> impl Iterator<Item = f64> + '_ {
        (0..self.len()).map(|k| self.at(k))
    }
}

/// Consecutive times of an [`OutputGrid`], as the integrator reads them.
#[derive(Clone, Copy, Debug)]
pub struct GridSlice<'a> {
    grid: &'a OutputGrid,
    from: usize,
    len: usize,
}

impl OutputTimes for GridSlice<'_> {
    fn len(&self) -> usize {
        self.len
    }
    fn at(&self, i: usize) -> f64 {
        self.grid.at(self.from + i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_ends_at_t_end_and_finds_segment_ends() {
        let g = OutputGrid::new(1.0, 0.3);
        let t: Vec<f64> = g.iter().collect();
        assert_eq!(t, [0.0, 0.3, 0.6, 0.8999999999999999, 1.0]);
        assert_eq!(OutputGrid::new(1.0, 0.25).len(), 5);
        assert_eq!(g.after(0, 0.6), 3);
        assert_eq!(g.after(3, 0.6), 3);
        assert_eq!(g.after(0, 1.0), 5);
        assert_eq!(g.after(0, -1.0), 0);
        let s = g.slice(1, 3);
        assert_eq!((s.len(), s.at(0), s.at(1)), (2, 0.3, 0.6));
        // A grid too long to count saturates instead of overflowing.
        assert_eq!(OutputGrid::new(1e300, 1e-300).len(), usize::MAX);
    }
}
