//! Iterative eigen-solvers over an operator known only by its products: Lanczos for the
//! largest eigenvalue of a symmetric operator, Arnoldi (explicitly restarted) for the extreme
//! eigenvalues of a non-symmetric one. The small projected problems are solved with nalgebra
//! (the tridiagonal one with `SymmetricEigen`, the Hessenberg one with its Schur form and
//! inverse iteration for the Ritz vectors).
//!
//! Both are deterministic: the start vector is a fixed sequence ([`start_vector`]) and every
//! loop is serial.
//!
//! Every iteration is capped: the Krylov loops by their `steps`/`krylov`/`restarts`, the dense
//! eigen-solvers by [`dense_eigenvalues`]'s and [`symmetric_largest`]'s QR sweep caps (nalgebra's
//! `schur()` and `symmetric_eigen()` iterate without a cap, and its Francis QR has no
//! exceptional shifts: on some Arnoldi Hessenberg matrices it never deflates). A solver that
//! hits a cap returns [`SolveError::NotConverged`].

use nalgebra::{Complex, DMatrix, DVector, Schur, SymmetricEigen};
use std::fmt;

/// Why an eigen-solver gave no answer: an operator product failed, or a dense eigen-solver
/// hit its iteration cap.
#[derive(Debug, Clone, PartialEq)]
pub enum SolveError<E> {
    /// A product of the operator failed.
    Operator(E),
    /// A dense eigen-solver did not converge within its cap.
    NotConverged(NotConverged),
}

/// A dense eigen-solver that hit its iteration cap.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("the {solver} of a {size}×{size} matrix did not converge in {sweeps} QR sweeps{note}")]
pub struct NotConverged {
    /// Which decomposition.
    pub solver: &'static str,
    /// The matrix's order.
    pub size: usize,
    /// The cap on QR sweeps.
    pub sweeps: usize,
    /// What else was tried, or that the matrix was not finite.
    pub note: &'static str,
}

impl<E: fmt::Display> fmt::Display for SolveError<E> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SolveError::Operator(e) => e.fmt(f),
            SolveError::NotConverged(e) => e.fmt(f),
        }
    }
}

impl<E: fmt::Debug + fmt::Display> std::error::Error for SolveError<E> {}

impl<E> From<NotConverged> for SolveError<E> {
    fn from(e: NotConverged) -> Self {
        SolveError::NotConverged(e)
    }
}

/// The looser deflation threshold [`dense_eigenvalues`] falls back to: a subdiagonal entry
/// that stagnates at rounding level above ε relative to its neighbours deflates below this.
/// The Krylov matrices come from finite-difference products accurate to ~10⁻⁸, so the
/// eigenvalues lose nothing that matters.
const DEFLATION: f64 = 1e-12;

/// QR sweeps allowed per eigenvalue (LAPACK's `dhseqr` allows 30).
const SWEEPS_PER_EIGENVALUE: usize = 50;

/// The eigenvalues of the small dense matrix `h` from its real Schur form, with at most
/// [`SWEEPS_PER_EIGENVALUE`] · n QR sweeps. When the Francis iteration stalls on `h` it is
/// tried once more on hᵀ (the same eigenvalues; nalgebra reduces it to a different Hessenberg
/// matrix, so the iteration takes another path).
pub fn dense_eigenvalues(h: &DMatrix<f64>) -> Result<DVector<Complex<f64>>, NotConverged> {
    let size = h.nrows();
    let sweeps = SWEEPS_PER_EIGENVALUE * size.max(1);
    let fail = |note| NotConverged {
        solver: "real Schur decomposition",
        size,
        sweeps,
        note,
    };
    if h.iter().any(|x| !x.is_finite()) {
        return Err(fail(" (the matrix is not finite)"));
    }
    let schur = |m: DMatrix<f64>| {
        Schur::try_new(m.clone(), f64::EPSILON, sweeps)
            .or_else(|| Schur::try_new(m, DEFLATION, sweeps))
            .map(|s| s.complex_eigenvalues())
    };
    // NOTE: nalgebra deflates a subdiagonal entry only against its two diagonal neighbours
    // (|h₊| ≤ ε (|hₘₘ| + |hₙₙ|)), never against the matrix's norm as LAPACK does: an
    // eigenvalue at rounding level (what is left of a projected-out rigid motion) then never
    // deflates. Shifting by σ = max |h| moves every diagonal entry away from 0 and changes no
    // eigenvector; the eigenvalues come back to within ε σ.
    let sigma = h.amax().max(f64::MIN_POSITIVE);
    let shifted = || {
        schur(h + DMatrix::<f64>::identity(size, size) * sigma)
            .map(|v| v.map(|z| z - Complex::new(sigma, 0.0)))
    };
    schur(h.clone())
        .or_else(shifted)
        .or_else(|| schur(h.transpose()))
        .ok_or_else(|| fail(", nor shifted by max |h|, nor on its transpose"))
}

/// The eigenvalues and eigenvectors of the small symmetric matrix `t`, with at most
/// [`SWEEPS_PER_EIGENVALUE`] · n QR sweeps.
pub fn symmetric_eigen(
    t: &DMatrix<f64>,
) -> Result<SymmetricEigen<f64, nalgebra::Dyn>, NotConverged> {
    let size = t.nrows();
    let sweeps = SWEEPS_PER_EIGENVALUE * size.max(1);
    let fail = |note| NotConverged {
        solver: "symmetric eigen-decomposition",
        size,
        sweeps,
        note,
    };
    if t.iter().any(|x| !x.is_finite()) {
        return Err(fail(" (the matrix is not finite)"));
    }
    SymmetricEigen::try_new(t.clone(), f64::EPSILON, sweeps).ok_or_else(|| fail(""))
}

/// The largest eigenvalue of the small symmetric matrix `t` ([`symmetric_eigen`]).
pub fn symmetric_largest(t: &DMatrix<f64>) -> Result<f64, NotConverged> {
    Ok(symmetric_eigen(t)?.eigenvalues.max())
}

/// A linear operator y = A x on ℝⁿ, given by its products; `E` is the error a product may
/// fail with (a force law that degenerates at a perturbed configuration).
pub trait Operator {
    /// The error of one product.
    type Error;
    /// The dimension n.
    fn dim(&self) -> usize;
    /// Writes A x into `y`.
    fn apply(&mut self, x: &[f64], y: &mut [f64]) -> Result<(), Self::Error>;
    /// Removes from `x` what the analysis leaves out (pinned nodes, rigid motions); the
    /// default keeps everything.
    fn project(&self, _x: &mut [f64]) {}
}

/// A deterministic start vector of length `n` with every component non-zero and no
/// structure a mesh would share (a low-discrepancy sequence), normalised.
pub fn start_vector(n: usize) -> Vec<f64> {
    // NOTE: the golden-ratio sequence; shifted to (-0.5, 0.5) and kept away from 0.
    let phi = 0.618_033_988_749_894_9_f64;
    let mut v: Vec<f64> = (0..n)
        .map(|i| {
            let u = ((i as f64 + 1.0) * phi).fract() - 0.5;
            if u.abs() < 0.05 { u + 0.1 } else { u }
        })
        .collect();
    normalise(&mut v);
    v
}

pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

pub(crate) fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

fn normalise(v: &mut [f64]) -> f64 {
    let n = norm(v);
    if n > 0.0 {
        v.iter_mut().for_each(|x| *x /= n);
    }
    n
}

/// Orthogonalises `w` against the columns in `basis` (twice: classical Gram–Schmidt with one
/// re-orthogonalisation), adding the coefficients into `h`.
fn orthogonalise(basis: &[Vec<f64>], w: &mut [f64], h: &mut [f64]) {
    for _ in 0..2 {
        for (j, v) in basis.iter().enumerate() {
            let c = dot(v, w);
            h[j] += c;
            w.iter_mut().zip(v).for_each(|(a, b)| *a -= c * b);
        }
    }
}

/// The result of [`lanczos`].
#[derive(Debug, Clone, PartialEq)]
pub struct LanczosResult {
    /// The largest Ritz value.
    pub largest: f64,
    /// Its residual bound |β_m s_m|, relative to |largest|.
    pub residual: f64,
    /// Operator products used.
    pub products: usize,
}

/// Lanczos with full re-orthogonalisation for the largest eigenvalue of a symmetric
/// operator: at most `steps` products, stopping early when the largest Ritz value's residual
/// falls below `tol` (relative). Only valid for a symmetric operator.
pub fn lanczos<O: Operator>(
    op: &mut O,
    steps: usize,
    tol: f64,
) -> Result<LanczosResult, SolveError<O::Error>> {
    let n = op.dim();
    let mut v = start_vector(n);
    op.project(&mut v);
    normalise(&mut v);
    let mut basis: Vec<Vec<f64>> = Vec::new();
    let mut alpha: Vec<f64> = Vec::new();
    let mut beta: Vec<f64> = Vec::new();
    let mut w = vec![0.0; n];
    let mut best = LanczosResult {
        largest: 0.0,
        residual: f64::INFINITY,
        products: 0,
    };
    for _ in 0..steps.min(n).max(1) {
        op.apply(&v, &mut w).map_err(SolveError::Operator)?;
        op.project(&mut w);
        best.products += 1;
        basis.push(v.clone());
        let mut h = vec![0.0; basis.len()];
        orthogonalise(&basis, &mut w, &mut h);
        alpha.push(h[basis.len() - 1]);
        let b = norm(&w);
        let k = alpha.len();
        let mut t = DMatrix::<f64>::zeros(k, k);
        for i in 0..k {
            t[(i, i)] = alpha[i];
            if i + 1 < k {
                t[(i, i + 1)] = beta[i];
                t[(i + 1, i)] = beta[i];
            }
        }
        let eig = symmetric_eigen(&t)?;
        let (imax, &lmax) = eig
            .eigenvalues
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .expect("k ≥ 1");
        best.largest = lmax;
        best.residual =
            (b * eig.eigenvectors[(k - 1, imax)]).abs() / lmax.abs().max(f64::MIN_POSITIVE);
        if best.residual < tol || b <= 1e-14 * lmax.abs().max(1e-300) {
            break;
        }
        beta.push(b);
        v.iter_mut().zip(&w).for_each(|(a, c)| *a = c / b);
    }
    Ok(best)
}

/// Which eigenvalues [`arnoldi`] looks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Want {
    /// The largest modulus |λ|.
    LargestModulus,
    /// The largest real part.
    LargestReal,
}

impl Want {
    fn key(self, z: Complex<f64>) -> f64 {
        match self {
            Want::LargestModulus => z.norm(),
            Want::LargestReal => z.re,
        }
    }
}

/// One approximate eigenpair from [`arnoldi`].
#[derive(Debug, Clone, PartialEq)]
pub struct Ritz {
    /// The Ritz value.
    pub value: Complex<f64>,
    /// The residual ‖A y − θ y‖ of the unit Ritz vector y (the Arnoldi estimate
    /// |h_{m+1,m}| |e_mᵀ s|), relative to the largest |θ| found.
    pub residual: f64,
    /// The Ritz vector y (complex, unit norm), as real and imaginary parts.
    pub vector: (Vec<f64>, Vec<f64>),
}

/// The result of [`arnoldi`].
#[derive(Debug, Clone, PartialEq)]
pub struct ArnoldiResult {
    /// The wanted Ritz pairs, best first.
    pub ritz: Vec<Ritz>,
    /// Operator products used.
    pub products: usize,
    /// Restarts done (0: one Krylov space was enough).
    pub restarts: usize,
}

/// Arnoldi with `krylov` vectors, explicitly restarted up to `restarts` times from the sum
/// of the wanted Ritz vectors (real and imaginary parts), for the `count` eigenvalues that
/// `want` prefers; stops when their residuals are all below `tol`.
pub fn arnoldi<O: Operator>(
    op: &mut O,
    krylov: usize,
    restarts: usize,
    want: Want,
    count: usize,
    tol: f64,
) -> Result<ArnoldiResult, SolveError<O::Error>> {
    let n = op.dim();
    let m = krylov.min(n).max(1);
    let mut start = start_vector(n);
    let mut products = 0;
    let mut result = ArnoldiResult {
        ritz: Vec::new(),
        products: 0,
        restarts: 0,
    };
    for restart in 0..=restarts {
        op.project(&mut start);
        if normalise(&mut start) == 0.0 {
            break;
        }
        let mut basis: Vec<Vec<f64>> = vec![start.clone()];
        let mut h = DMatrix::<f64>::zeros(m + 1, m);
        let mut w = vec![0.0; n];
        let mut size = m;
        for j in 0..m {
            op.apply(&basis[j], &mut w).map_err(SolveError::Operator)?;
            op.project(&mut w);
            products += 1;
            let mut col = vec![0.0; j + 1];
            orthogonalise(&basis, &mut w, &mut col);
            for (i, c) in col.iter().enumerate() {
                h[(i, j)] = *c;
            }
            let b = norm(&w);
            h[(j + 1, j)] = b;
            let scale = col.iter().map(|c| c.abs()).fold(b, f64::max);
            if b <= 1e-13 * scale || j + 1 == n {
                size = j + 1;
                break;
            }
            if j + 1 < m {
                basis.push(w.iter().map(|x| x / b).collect());
            }
        }
        let hm = h.view((0, 0), (size, size)).into_owned();
        let beta = h[(size, size - 1)];
        let values = dense_eigenvalues(&hm)?;
        let mut order: Vec<usize> = (0..size).collect();
        order.sort_by(|&a, &b| want.key(values[b]).total_cmp(&want.key(values[a])));
        let largest = values.iter().map(|z| z.norm()).fold(0.0, f64::max);
        let mut ritz: Vec<Ritz> = Vec::new();
        for &i in &order {
            let theta = values[i];
            // A conjugate pair gives the same real information once.
            if theta.im < 0.0
                && ritz
                    .iter()
                    .any(|r| (r.value - theta.conj()).norm() <= 1e-10 * largest.max(1e-300))
            {
                continue;
            }
            let s = hessenberg_eigenvector(&hm, theta);
            let residual = beta * s[size - 1].norm() / largest.max(f64::MIN_POSITIVE);
            let mut re = vec![0.0; n];
            let mut im = vec![0.0; n];
            for (k, v) in basis.iter().take(size).enumerate() {
                let c = s[k];
                for ((r, q), x) in re.iter_mut().zip(im.iter_mut()).zip(v) {
                    *r += c.re * x;
                    *q += c.im * x;
                }
            }
            ritz.push(Ritz {
                value: theta,
                residual,
                vector: (re, im),
            });
            if ritz.len() == count {
                break;
            }
        }
        result = ArnoldiResult {
            ritz,
            products,
            restarts: restart,
        };
        let converged = result.ritz.iter().all(|r| r.residual < tol);
        if converged || size < m {
            break;
        }
        // NOTE: an explicit restart from the wanted Ritz vectors' sum keeps their directions
        // and drops the rest; cheap to write, slower than an implicit restart, enough here.
        start.fill(0.0);
        for r in &result.ritz {
            for ((s, a), b) in start.iter_mut().zip(&r.vector.0).zip(&r.vector.1) {
                *s += a + b;
            }
        }
    }
    result.products = products;
    Ok(result)
}

/// The unit eigenvector of the small matrix `h` for its eigenvalue `theta`, by two steps of
/// inverse iteration on h − θ' I with θ' a hair off θ (so that the factorisation exists).
fn hessenberg_eigenvector(h: &DMatrix<f64>, theta: Complex<f64>) -> DVector<Complex<f64>> {
    let k = h.nrows();
    let hc: DMatrix<Complex<f64>> = h.map(|x| Complex::new(x, 0.0));
    let scale = h.amax().max(f64::MIN_POSITIVE);
    let shift = theta + Complex::new(1e-10 * scale, 1e-10 * scale);
    let a = hc - DMatrix::<Complex<f64>>::identity(k, k) * shift;
    let lu = a.lu();
    let mut x = DVector::<Complex<f64>>::from_element(k, Complex::new(1.0, 0.0));
    for _ in 0..3 {
        match lu.solve(&x) {
            Some(y) if y.iter().all(|z| z.re.is_finite() && z.im.is_finite()) => {
                let n = y.norm();
                if n == 0.0 {
                    break;
                }
                x = y / Complex::new(n, 0.0);
            }
            _ => break,
        }
    }
    let n = x.norm();
    x / Complex::new(n, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A dense matrix as an operator.
    struct Dense(DMatrix<f64>);

    impl Operator for Dense {
        type Error = ();
        fn dim(&self) -> usize {
            self.0.nrows()
        }
        fn apply(&mut self, x: &[f64], y: &mut [f64]) -> Result<(), ()> {
            let v = &self.0 * DVector::from_column_slice(x);
            y.copy_from_slice(v.as_slice());
            Ok(())
        }
    }

    fn matrix(n: usize, symmetric: bool) -> DMatrix<f64> {
        let mut seed = 12345u64;
        let mut rand = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let a = DMatrix::from_fn(n, n, |_, _| rand());
        if symmetric { &a + a.transpose() } else { a }
    }

    #[test]
    fn lanczos_finds_the_largest_eigenvalue_of_a_symmetric_matrix() {
        let a = matrix(60, true);
        let exact = symmetric_largest(&a).unwrap();
        let r = lanczos(&mut Dense(a), 60, 1e-12).unwrap();
        assert!(
            (r.largest - exact).abs() < 1e-9 * exact.abs(),
            "{r:?} vs {exact}"
        );
    }

    #[test]
    fn arnoldi_finds_the_largest_modulus_and_the_rightmost_eigenvalue() {
        let a = matrix(40, false);
        let values = dense_eigenvalues(&a).unwrap();
        let by_modulus = values.iter().map(|z| z.norm()).fold(0.0, f64::max);
        let rightmost = values
            .iter()
            .map(|z| z.re)
            .fold(f64::NEG_INFINITY, f64::max);
        let r = arnoldi(&mut Dense(a.clone()), 40, 0, Want::LargestModulus, 1, 1e-10).unwrap();
        assert!(
            (r.ritz[0].value.norm() - by_modulus).abs() < 1e-8,
            "{:?}",
            r.ritz[0].value
        );
        let r = arnoldi(&mut Dense(a), 40, 0, Want::LargestReal, 1, 1e-10).unwrap();
        assert!((r.ritz[0].value.re - rightmost).abs() < 1e-8);
        // A Ritz vector is an eigenvector: ‖A y − θ y‖ small.
        assert!(r.ritz[0].residual < 1e-8);
    }

    #[test]
    fn dense_eigenvalues_of_a_companion_matrix_and_of_a_non_finite_one() {
        // nalgebra issue 611: the companion matrix of z¹¹ − c, on which an uncapped `schur()`
        // looped in 2019. Its eigenvalues are the 11 roots of c.
        let c = 1.774_809_211_101_797_7_f64;
        let mut a = DMatrix::<f64>::zeros(11, 11);
        a[(0, 10)] = c;
        for i in 1..11 {
            a[(i, i - 1)] = 1.0;
        }
        let values = dense_eigenvalues(&a).unwrap();
        for z in values.iter() {
            assert!((z.norm() - c.powf(1.0 / 11.0)).abs() < 1e-8, "{z}");
        }
        // A matrix that is not finite is refused before any sweep.
        a[(3, 2)] = f64::NAN;
        let e = dense_eigenvalues(&a).unwrap_err();
        assert!(e.to_string().contains("not finite"), "{e}");
        let e = symmetric_eigen(&(&a + a.transpose())).unwrap_err();
        assert!(e.to_string().contains("not finite"), "{e}");
    }

    #[test]
    fn dense_eigenvalues_deflate_the_hessenberg_nalgebra_stalls_on() {
        // The 60 × 60 Hessenberg matrix of Arnoldi on K (stretching, bending, volume_uniform
        // on the deformed icosphere 1 at its rest shape, rigid motions projected out: one
        // eigenvalue at rounding level), written with `{:e}` (exact digits). At ε nalgebra's
        // Schur form never finishes on it: the first version of the analysis hung here.
        let text = include_str!("testdata/stalled-hessenberg-60.txt");
        let rows: Vec<Vec<f64>> = text
            .lines()
            .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
            .collect();
        let h = DMatrix::from_fn(60, 60, |i, j| rows[i][j]);
        assert!(
            Schur::try_new(h.clone(), f64::EPSILON, 20_000).is_none(),
            "nalgebra now deflates this matrix at ε: the fallbacks may be dropped"
        );
        let values = dense_eigenvalues(&h).unwrap();
        let largest = values.iter().map(|z| z.norm()).fold(0.0, f64::max);
        let smallest = values
            .iter()
            .map(|z| z.norm())
            .fold(f64::INFINITY, f64::min);
        // numpy.linalg.eigvals (LAPACK dhseqr) of the same file: 26.099270109550083, 3.5e-17.
        assert!(
            (largest - 26.099_270_109_550_083).abs() < 1e-9 * largest,
            "{largest}"
        );
        assert!(smallest < 1e-10 * largest, "{smallest}");
    }

    #[test]
    fn restarted_arnoldi_converges_with_few_vectors() {
        let mut a = DMatrix::<f64>::zeros(200, 200);
        for i in 0..200 {
            a[(i, i)] = 1.0 + i as f64 / 10.0;
            if i + 1 < 200 {
                a[(i, i + 1)] = 0.3;
            }
        }
        let r = arnoldi(&mut Dense(a), 20, 30, Want::LargestModulus, 1, 1e-9).unwrap();
        assert!((r.ritz[0].value.re - 20.9).abs() < 1e-6, "{:?}", r.ritz[0]);
        assert!(r.restarts > 0);
    }
}
