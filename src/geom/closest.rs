//! The project's one closest-pair routine: the smallest distance between
//! two of a set of points, and which two.
//!
//! Exact (each point's nearest other from the k-d tree, [`super::kdtree`]),
//! in parallel and deterministic: the pair is the smallest (squared
//! distance, i, j) with i < j, so ties go to the lowest-numbered points
//! whatever the order of the work. The distance is `√(dx² + dy² + dz²)`,
//! summed in that order. A caller with a limit (positions that must be
//! some distance apart) compares the distance itself.

use rayon::prelude::*;

use super::kdtree::KdTree;

/// The smallest distance between two of `points` and the two, as
/// `(distance, i, j)` with i < j; `None` for fewer than two points.
/// Coincident points give distance 0; NaN coordinates never pair.
#[must_use]
pub fn closest_pair(points: &[[f64; 3]]) -> Option<(f64, usize, usize)> {
    if points.len() < 2 {
        return None;
    }
    let tree = KdTree::new(points);
    points
        .par_iter()
        .enumerate()
        .filter_map(|(i, p)| {
            let nn = tree.nearest2(p);
            // The nearest is the point itself (or a copy of it, at distance 0).
            let (other, d) = if nn.first as usize == i { (nn.second, nn.d2) } else { (nn.first, nn.d1) };
            (other != u32::MAX).then_some((d, i, other as usize))
        })
        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)))
        .map(|(d, i, j)| (d.sqrt(), i.min(j), i.max(j)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn brute(p: &[[f64; 3]]) -> Option<(f64, usize, usize)> {
        let mut best: Option<(f64, usize, usize)> = None;
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                let d =
                    ((p[j][0] - p[i][0]).powi(2) + (p[j][1] - p[i][1]).powi(2) + (p[j][2] - p[i][2]).powi(2)).sqrt();
                if best.is_none_or(|b| d < b.0) {
                    best = Some((d, i, j));
                }
            }
        }
        best
    }

    #[test]
    fn it_is_brute_forces_pair_ties_to_the_lowest_numbered() {
        let mut r = Rng::new(11, 0);
        for n in [0usize, 1, 2, 3, 17, 300] {
            let p: Vec<[f64; 3]> = (0..n).map(|_| [r.next_f64() * 20.0, r.next_f64() * 20.0, r.next_f64()]).collect();
            assert_eq!(closest_pair(&p), brute(&p), "n = {n}");
        }
        // A grid: every neighbour at the same distance.
        #[allow(clippy::cast_precision_loss)]
        let grid: Vec<[f64; 3]> = (0..60).map(|k| [(k % 6) as f64 * 0.5, (k / 6) as f64 * 0.5, 0.0]).collect();
        assert_eq!(closest_pair(&grid), Some((0.5, 0, 1)));
        assert_eq!(closest_pair(&grid), brute(&grid));
        // Coincident points, last in the list.
        let mut dup = grid.clone();
        dup.push(grid[7]);
        assert_eq!(closest_pair(&dup), Some((0.0, 7, 60)));
    }
}
