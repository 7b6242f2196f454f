//! Surface normals from neighbouring points: principal component analysis of the `k` nearest
//! points (k-d tree, `kiddo`), for the incidence-angle term of [`crate::propagate`].
//!
//! For each point the `k` nearest points (itself included) give the scatter matrix
//! `S = Σ (pᵢ − p̄)(pᵢ − p̄)ᵀ`; the normal is the eigenvector of its smallest eigenvalue. A
//! neighbourhood that is not a surface (fewer than three distinct points, or collinear: the
//! middle eigenvalue below 1e-6 of the largest, as along a single scan line) has no normal
//! (`None`); the caller then falls back to the vertical. The normal's sign is irrelevant to the
//! incidence angle (`|u·n|`). Points are taken relative to the first one, in ECEF, so the
//! normals are ECEF vectors.

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use rayon::prelude::*;
use std::num::NonZeroUsize;

/// The PCA normal of each point from its `k` nearest neighbours (ECEF unit vectors), or `None`.
pub fn pca_normals(points: &[Vector3<f64>], k: usize) -> Vec<Option<Vector3<f64>>> {
    if points.len() < 3 || k < 3 {
        return vec![None; points.len()];
    }
    let origin = points[0];
    let local: Vec<[f64; 3]> = points
        .iter()
        .map(|p| {
            let d = p - origin;
            [d.x, d.y, d.z]
        })
        .collect();
    let tree: ImmutableKdTree<f64, 3> = match ImmutableKdTree::new_from_slice(&local) {
        Ok(t) => t,
        Err(_) => return vec![None; points.len()],
    };
    let k = NonZeroUsize::new(k.min(points.len())).expect("k >= 3");
    local
        .par_iter()
        .map(|q| {
            let nn = tree.query(q).nearest_n::<SquaredEuclidean<f64>>(k).execute();
            let mut mean = Vector3::zeros();
            for r in &nn {
                let p = &local[r.item as usize];
                mean += Vector3::new(p[0], p[1], p[2]);
            }
            mean /= nn.len() as f64;
            let mut s = Matrix3::zeros();
            for r in &nn {
                let p = &local[r.item as usize];
                let d = Vector3::new(p[0], p[1], p[2]) - mean;
                s += d * d.transpose();
            }
            plane_normal(&s)
        })
        .collect()
}

/// The normal of a scatter matrix's best-fitting plane, or `None` if it is not a surface.
pub fn plane_normal(scatter: &Matrix3<f64>) -> Option<Vector3<f64>> {
    let eig = SymmetricEigen::new(*scatter);
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|a, b| eig.eigenvalues[*a].total_cmp(&eig.eigenvalues[*b]));
    let (l_mid, l_max) = (eig.eigenvalues[idx[1]], eig.eigenvalues[idx[2]]);
    if l_max.is_nan() || l_max <= 0.0 || l_mid < 1e-6 * l_max {
        return None;
    }
    let n = eig.eigenvectors.column(idx[0]).into_owned();
    Some(n / n.norm())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn normals_of_an_inclined_plane_are_recovered() {
        // A 40 m × 40 m plane tilted 25° about an arbitrary axis, 1 m spacing, 1 cm noise, placed
        // far from the origin (as ECEF points are).
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let n_true = Vector3::new(0.3, -0.2, 0.9).normalize();
        let u = n_true.cross(&Vector3::x()).normalize();
        let v = n_true.cross(&u);
        let base = Vector3::new(-2.7e6, -4.3e6, 3.9e6);
        let pts: Vec<_> = (0..1600)
            .map(|i| {
                let (a, b) = ((i % 40) as f64, (i / 40) as f64);
                base + u * a + v * b + n_true * rng.random_range(-0.01..0.01)
            })
            .collect();
        let normals = pca_normals(&pts, 12);
        for n in &normals {
            let n = n.expect("a plane has normals");
            // 1 cm uniform noise (σ ≈ 6 mm) over ~3 m neighbourhoods tilts a fit by ≈ 2e-3 rad;
            // 1e-2 rad bounds the worst of 1600.
            assert!(n.dot(&n_true).abs() > (1e-2f64).cos(), "{n:?}");
        }
    }

    #[test]
    fn collinear_points_have_no_normal() {
        let pts: Vec<_> = (0..50).map(|i| Vector3::new(i as f64, 2.0 * i as f64, 0.5)).collect();
        assert!(pca_normals(&pts, 8).iter().all(|n| n.is_none()));
        assert!(pca_normals(&pts[..2], 8).iter().all(|n| n.is_none()));
    }
}
