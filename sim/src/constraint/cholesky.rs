//! The dense Cholesky factorisation of the constraint solve's symmetric positive-definite matrices.

/// A dense Cholesky factorisation `L Lᵀ` of a small symmetric positive definite matrix (row-major), of
/// which it reads the lower triangle only.
#[derive(Debug, Clone, Default)]
pub(crate) struct Cholesky {
    pub(crate) l: Vec<f64>,
    pub(crate) n: usize,
    /// Each row's first nonzero column ([`Cholesky::factor`]).
    pub(crate) first: Vec<usize>,
}

impl Cholesky {
    pub(crate) fn new(a: Vec<f64>, n: usize) -> Option<Cholesky> {
        let mut c = Cholesky { l: a, n, first: Vec::new() };
        c.factor().then_some(c)
    }

    /// Factors the `n` x `n` matrix `a` into this one's storage; false where it is not positive definite.
    pub(crate) fn factor_from(&mut self, a: &[f64], n: usize) -> bool {
        self.l.clear();
        self.l.extend_from_slice(a);
        self.n = n;
        self.factor()
    }

    /// Factors `l` (a symmetric matrix, of which only the lower triangle is read) in place.
    pub(crate) fn factor(&mut self) -> bool {
        let n = self.n;
        // Each row's first nonzero column, which the factor keeps (its envelope): the coupled solve's
        // matrix is block-diagonal, the arm's and the object's, whenever no contact joins them. The
        // zeros left out of the sums below add nothing to them, so the factor is the dense one.
        self.first.clear();
        self.first.extend((0..n).map(|i| self.l[i * n..i * n + i].iter().position(|&x| x != 0.0).unwrap_or(i)));
        let first = &self.first;
        // Row by row (each entry's sum is the column-by-column one's), over row slices for the inner
        // products' sake.
        for (i, &first_i) in first.iter().enumerate() {
            let (above, below) = self.l.split_at_mut(i * n);
            let row_i = &mut below[..n];
            for (j, row_j) in above.chunks_exact(n).enumerate().skip(first_i) {
                let k0 = first_i.max(first[j]);
                let mut s = row_i[j];
                for (x, y) in row_i[k0..j].iter().zip(&row_j[k0..j]) {
                    s -= x * y;
                }
                row_i[j] = s / row_j[j];
            }
            let mut d = row_i[i];
            for x in &row_i[first_i..i] {
                d -= x * x;
            }
            if !(d > 0.0) {
                return false;
            }
            row_i[i] = d.sqrt();
        }
        true
    }

    pub(crate) fn solve(&self, b: &mut [f64]) {
        let (l, n, first) = (&self.l, self.n, &self.first);
        for i in 0..n {
            let mut s = b[i];
            for (x, y) in l[i * n + first[i]..i * n + i].iter().zip(&b[first[i]..i]) {
                s -= x * y;
            }
            b[i] = s / l[i * n + i];
        }
        for i in (0..n).rev() {
            let mut s = b[i];
            for k in i + 1..n {
                if first[k] <= i {
                    s -= l[k * n + i] * b[k];
                }
            }
            b[i] = s / l[i * n + i];
        }
    }
}
