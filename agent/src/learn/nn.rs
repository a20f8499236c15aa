//! Dense multilayer perceptrons with hand-written backward passes and Adam.
//!
//! Why hand-written: TD3 needs nothing but small dense ReLU networks (2 x 256 hidden), and no
//! pure-Rust crate trains those fast on a CPU. candle 0.11 measured about 3x slower than PyTorch on
//! one TD3 update (45 vs 148 updates/s, measured on a 2-core Xeon in 2026) and its tree pulls in C++
//! (tokenizers -> esaxx-rs), which breaks the "no C dependencies" rule. A dense layer's forward and
//! backward are three matrix products, so this module is a thin layer over
//! [`matrixmultiply::sgemm`] plus a few element-wise loops.
//!
//! # Layout
//! * Batches are row-major `[batch, features]` `f32` slices (`len = batch * features`).
//! * Each layer stores its weight exactly like PyTorch's `nn.Linear`: `[out, in]` row-major, then
//!   its bias `[out]`. All layers live in one flat parameter vector (`l1.weight, l1.bias, l2.weight,
//!   ...`), so Adam, Polyak averaging and gradient buffers are single loops over one slice, and a
//!   checkpoint maps one-to-one onto PyTorch's `state_dict` names and shapes.
//! * The transposes that forward (`X W^T`) and backward (`dY^T X`) need are expressed through
//!   sgemm's row/column strides, so no matrix is ever copied to be transposed.
//!
//! # Threads
//! matrixmultiply (built with its `threading` feature in this workspace) reads the environment
//! variable `MATMUL_NUM_THREADS` **once**, at the first sgemm call of the process, and then uses that
//! many threads (clamped to 1..=4; unset means the number of physical cores). Products smaller than
//! about `m*k + k*n < 32768` stay single-threaded whatever the setting. To choose the count, set the
//! variable before the process starts (`MATMUL_NUM_THREADS=1 agent ...`) or call
//! [`set_gemm_threads`] first thing in `main`, before any other thread exists. [`crate::learn::td3::Td3`]
//! has its own, coarser parallelism (the twin critics and the two halves of a batch run on two
//! scoped threads); it turns that on only under `MATMUL_NUM_THREADS=1`, because two threads that
//! both call a threaded sgemm queue on matrixmultiply's single helper thread.
//!
//! # Allocation
//! [`Mlp::forward`] keeps every layer's activations in a caller-owned [`Workspace`] and
//! [`Mlp::backward`] writes into caller-owned gradient buffers; after the first call at the largest
//! batch size neither allocates.

use rand::{Rng, RngExt};
use std::fmt;

/// Activation applied to the last layer (hidden layers are always ReLU, as in TD3's networks).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Activation {
    /// No squashing: critics output an unbounded Q value.
    Identity,
    /// `tanh`: the actor's output in `[-1, 1]`, scaled by `max_action` by the caller.
    Tanh,
}

/// Error from importing parameters whose name, shape or length does not match the network.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NnError(pub String);

impl fmt::Display for NnError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for NnError {}

/// Sets `MATMUL_NUM_THREADS`, which matrixmultiply reads once at its first product.
///
/// It has an effect only if called before the first sgemm of the process (any network forward),
/// and only if the variable is not already set (an explicit environment wins, so users can
/// override a program's default from the shell). Returns the value in force afterwards.
///
/// # Safety
/// Writes the process environment: no other thread may be running, or reading the environment,
/// while it is called (the reason `std::env::set_var` is `unsafe` in Rust 2024). Call it first
/// thing in `main`.
pub unsafe fn set_gemm_threads(threads: usize) -> String {
    const VAR: &str = "MATMUL_NUM_THREADS";
    match std::env::var(VAR) {
        Ok(v) if !v.is_empty() => v,
        _ => {
            let v = threads.max(1).to_string();
            // SAFETY: forwarded to the caller (single-threaded at this point).
            unsafe { std::env::set_var(VAR, &v) };
            v
        }
    }
}

/// `C[m,n] = A[m,k] * B[k,n] + beta * C` with arbitrary strides for A and B and row stride `rsc`
/// (unit column stride) for C; checks that every index lies inside its slice, then calls sgemm.
#[allow(clippy::too_many_arguments)]
#[inline]
fn gemm(
    m: usize,
    k: usize,
    n: usize,
    a: &[f32],
    rsa: usize,
    csa: usize,
    b: &[f32],
    rsb: usize,
    csb: usize,
    beta: f32,
    c: &mut [f32],
    rsc: usize,
) {
    if m == 0 || n == 0 {
        return;
    }
    if k > 0 {
        assert!((m - 1) * rsa + (k - 1) * csa < a.len(), "gemm: A out of bounds");
        assert!((k - 1) * rsb + (n - 1) * csb < b.len(), "gemm: B out of bounds");
    }
    assert!((m - 1) * rsc + (n - 1) < c.len(), "gemm: C out of bounds");
    // SAFETY: the asserts above keep every element that sgemm reads or writes inside the slices;
    // C's strides (rsc >= n is implied by callers, unit column stride) do not alias.
    unsafe {
        matrixmultiply::sgemm(
            m,
            k,
            n,
            1.0,
            a.as_ptr(),
            rsa as isize,
            csa as isize,
            b.as_ptr(),
            rsb as isize,
            csb as isize,
            beta,
            c.as_mut_ptr(),
            rsc as isize,
            1,
        );
    }
}

/// Defines an element-wise kernel twice: for baseline x86-64 (SSE2) and for AVX2+FMA, chosen
/// once per call by a cached CPU-feature check. Rust never contracts `a * b + c` into an FMA on
/// its own, so both versions give bitwise the same results (runs stay reproducible across CPUs).
macro_rules! multiversion {
    ($(#[$m:meta])* fn $name:ident($($arg:ident : $ty:ty),* $(,)?) $body:block) => {
        $(#[$m])*
        #[allow(clippy::too_many_arguments)]
        fn $name($($arg: $ty),*) {
            #[inline(always)]
            #[allow(clippy::too_many_arguments)]
            fn inner($($arg: $ty),*) $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2,fma")]
                #[allow(clippy::too_many_arguments)]
                fn wide($($arg: $ty),*) {
                    inner($($arg),*)
                }
                if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                    // SAFETY: the running CPU has the features `wide` was compiled for.
                    return unsafe { wide($($arg),*) };
                }
            }
            inner($($arg),*)
        }
    };
}

multiversion! {
    /// `y = max(y + bias, 0)` row by row (`y` is `[rows, bias.len()]`).
    fn bias_relu(y: &mut [f32], bias: &[f32]) {
        for row in y.chunks_exact_mut(bias.len()) {
            for (v, &b) in row.iter_mut().zip(bias) {
                let t = *v + b;
                *v = if t > 0.0 { t } else { 0.0 };
            }
        }
    }
}

multiversion! {
    /// `y += bias` row by row.
    fn bias_add(y: &mut [f32], bias: &[f32]) {
        for row in y.chunks_exact_mut(bias.len()) {
            for (v, &b) in row.iter_mut().zip(bias) {
                *v += b;
            }
        }
    }
}

multiversion! {
    /// ReLU derivative: zero `d` where the layer's output `h` is not positive (branch-free, so it
    /// vectorises and does not mispredict on the random sign pattern).
    fn relu_mask(d: &mut [f32], h: &[f32]) {
        for (d, &h) in d.iter_mut().zip(h) {
            *d = if h > 0.0 { *d } else { 0.0 };
        }
    }
}

multiversion! {
    /// Bias gradient: `db[j] = sum over rows of delta[row, j]`.
    fn col_sum(db: &mut [f32], delta: &[f32]) {
        db.fill(0.0);
        for row in delta.chunks_exact(db.len()) {
            for (s, &d) in db.iter_mut().zip(row) {
                *s += d;
            }
        }
    }
}

multiversion! {
    /// `target = tau * online + (1 - tau) * target`.
    fn polyak(target: &mut [f32], online: &[f32], tau: f32) {
        let keep = 1.0 - tau;
        for (t, &o) in target.iter_mut().zip(online) {
            *t = tau * o + keep * *t;
        }
    }
}

multiversion! {
    /// The Adam moment and parameter update (see [`Adam::step`]).
    fn adam_kernel(
        params: &mut [f32],
        grads: &[f32],
        m: &mut [f32],
        v: &mut [f32],
        b1: f32,
        b2: f32,
        eps: f32,
        step_size: f32,
        bc2_sqrt: f32,
    ) {
        for (((p, &g), m), v) in params.iter_mut().zip(grads).zip(m.iter_mut()).zip(v.iter_mut()) {
            *m += (1.0 - b1) * (g - *m);
            *v = b2 * *v + (1.0 - b2) * g * g;
            let denom = v.sqrt() / bc2_sqrt + eps;
            *p -= step_size * (*m / denom);
        }
    }
}

multiversion! {
    /// Single-output layer forward, `y[r] = x[r, :] . w` (sgemm pads n = 1 to its 8-wide kernel,
    /// wasting 7/8 of the work on every critic head). Eight partial sums keep it vectorised.
    fn rows_dot(y: &mut [f32], x: &[f32], w: &[f32]) {
        for (y, row) in y.iter_mut().zip(x.chunks_exact(w.len())) {
            let mut acc = [0.0f32; 8];
            let (rc, wc) = (row.chunks_exact(8), w.chunks_exact(8));
            let (rr, wr) = (rc.remainder(), wc.remainder());
            for (r, w) in rc.zip(wc) {
                for j in 0..8 {
                    acc[j] += r[j] * w[j];
                }
            }
            let mut t = ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
            for (r, w) in rr.iter().zip(wr) {
                t += r * w;
            }
            *y = t;
        }
    }
}

multiversion! {
    /// Single-output layer weight gradient, `gw = sum_r delta[r] * x[r, :]`.
    fn weighted_row_sum(gw: &mut [f32], delta: &[f32], x: &[f32]) {
        gw.fill(0.0);
        for (&d, row) in delta.iter().zip(x.chunks_exact(gw.len())) {
            for (g, &v) in gw.iter_mut().zip(row) {
                *g += d * v;
            }
        }
    }
}

multiversion! {
    /// Single-output layer input gradient, `gx[r, :] = delta[r] * w` (an outer product).
    fn outer(gx: &mut [f32], delta: &[f32], w: &[f32]) {
        for (&d, row) in delta.iter().zip(gx.chunks_exact_mut(w.len())) {
            for (g, &v) in row.iter_mut().zip(w) {
                *g = d * v;
            }
        }
    }
}

/// `Y[batch, out] = X[batch, in] W^T` for a weight `W` stored `[out, in]`.
fn linear_forward(x: &[f32], batch: usize, l: Layer, w: &[f32], y: &mut [f32]) {
    if l.fan_out == 1 {
        rows_dot(y, x, w);
    } else {
        // W^T as sgemm's B: row stride 1, column stride fan_in (no copy).
        gemm(batch, l.fan_in, l.fan_out, x, l.fan_in, 1, w, 1, l.fan_in, 0.0, y, l.fan_out);
    }
}

/// `dW[out, in] = delta^T X` (delta is `[batch, out]`, read transposed through strides).
fn linear_grad_w(delta: &[f32], x: &[f32], batch: usize, l: Layer, gw: &mut [f32]) {
    if l.fan_out == 1 {
        weighted_row_sum(gw, delta, x);
    } else {
        gemm(l.fan_out, batch, l.fan_in, delta, 1, l.fan_out, x, l.fan_in, 1, 0.0, gw, l.fan_in);
    }
}

/// `dX[batch, in] = delta W`.
fn linear_grad_x(delta: &[f32], w: &[f32], batch: usize, l: Layer, gx: &mut [f32]) {
    if l.fan_out == 1 {
        outer(gx, delta, w);
    } else {
        gemm(batch, l.fan_out, l.fan_in, delta, l.fan_out, 1, w, l.fan_in, 1, 0.0, gx, l.fan_in);
    }
}

/// Where one layer's weight and bias sit inside the flat parameter vector.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Layer {
    fan_in: usize,
    fan_out: usize,
    /// Offset of the `[fan_out, fan_in]` weight.
    w: usize,
    /// Offset of the `[fan_out]` bias.
    b: usize,
}

/// A dense ReLU network: `sizes[0]` inputs, hidden ReLU layers, `sizes.last()` outputs with
/// [`Activation`] `output`. Holds parameters only; activations live in a [`Workspace`], so the
/// same network can be evaluated for several batches at once and targets are plain clones.
#[derive(Clone, Debug, PartialEq)]
pub struct Mlp {
    sizes: Vec<usize>,
    output: Activation,
    layers: Vec<Layer>,
    params: Vec<f32>,
}

impl Mlp {
    /// Builds a network with layer widths `sizes` (input first, at least two entries) and
    /// initialises it like PyTorch's `nn.Linear`: every weight and bias of a layer with `fan_in`
    /// inputs is drawn from `U(-1/sqrt(fan_in), 1/sqrt(fan_in))`, layer by layer, weight first.
    pub fn new(sizes: &[usize], output: Activation, rng: &mut impl Rng) -> Self {
        let mut net = Self::zeros(sizes, output);
        for l in net.layers.clone() {
            let bound = 1.0 / (l.fan_in as f32).sqrt();
            let end = l.b + l.fan_out;
            for p in &mut net.params[l.w..end] {
                *p = rng.random_range(-bound..bound);
            }
        }
        net
    }

    /// Same shape as [`Mlp::new`] with every parameter zero (for tests and for loading).
    pub fn zeros(sizes: &[usize], output: Activation) -> Self {
        assert!(sizes.len() >= 2, "an Mlp needs an input and an output size");
        assert!(sizes.iter().all(|&s| s > 0), "layer sizes must be positive");
        let mut layers = Vec::with_capacity(sizes.len() - 1);
        let mut off = 0;
        for win in sizes.windows(2) {
            let (fan_in, fan_out) = (win[0], win[1]);
            layers.push(Layer { fan_in, fan_out, w: off, b: off + fan_in * fan_out });
            off += fan_in * fan_out + fan_out;
        }
        Self { sizes: sizes.to_vec(), output, layers, params: vec![0.0; off] }
    }

    /// Layer widths, input first.
    pub fn sizes(&self) -> &[usize] {
        &self.sizes
    }

    /// Number of input features.
    pub fn input_dim(&self) -> usize {
        self.sizes[0]
    }

    /// Number of outputs.
    pub fn output_dim(&self) -> usize {
        *self.sizes.last().unwrap()
    }

    /// Total number of scalars (the length of [`Mlp::parameters`] and of a gradient buffer).
    pub fn num_params(&self) -> usize {
        self.params.len()
    }

    /// All parameters, flat: `l1.weight, l1.bias, l2.weight, ...` (see the module doc).
    pub fn parameters(&self) -> &[f32] {
        &self.params
    }

    /// All parameters, flat and writable (for optimisers and tests).
    pub fn parameters_mut(&mut self) -> &mut [f32] {
        &mut self.params
    }

    /// `(name, shape, values)` per tensor, named and shaped like a PyTorch module with layers
    /// `l1, l2, ...` (`l1.weight` is `[out, in]`), ready for a safetensors writer.
    pub fn named_parameters(&self) -> Vec<(String, Vec<usize>, &[f32])> {
        let mut out = Vec::with_capacity(2 * self.layers.len());
        for (i, l) in self.layers.iter().enumerate() {
            out.push((format!("l{}.weight", i + 1), vec![l.fan_out, l.fan_in], &self.params[l.w..l.b]));
            out.push((format!("l{}.bias", i + 1), vec![l.fan_out], &self.params[l.b..l.b + l.fan_out]));
        }
        out
    }

    /// Copies one tensor in by name; errors if the name is unknown or the shape differs.
    pub fn load_parameter(&mut self, name: &str, shape: &[usize], data: &[f32]) -> Result<(), NnError> {
        for (i, l) in self.layers.iter().enumerate() {
            let (range, want) = if name == format!("l{}.weight", i + 1) {
                (l.w..l.b, vec![l.fan_out, l.fan_in])
            } else if name == format!("l{}.bias", i + 1) {
                (l.b..l.b + l.fan_out, vec![l.fan_out])
            } else {
                continue;
            };
            if shape != want.as_slice() || data.len() != range.len() {
                return Err(NnError(format!(
                    "{name}: expected shape {want:?}, got {shape:?} with {} values",
                    data.len()
                )));
            }
            self.params[range].copy_from_slice(data);
            return Ok(());
        }
        Err(NnError(format!("unknown parameter {name}")))
    }

    /// Polyak averaging towards `online`: `self = tau * online + (1 - tau) * self` (TD3's soft
    /// target update, Algorithm 1 lines 19-20).
    pub fn soft_update_from(&mut self, online: &Mlp, tau: f32) {
        assert_eq!(self.sizes, online.sizes, "soft update between different shapes");
        soft_update(&mut self.params, &online.params, tau);
    }

    /// Forward pass of `batch` rows of `input` (`[batch, input_dim]`); keeps every layer's
    /// output in `ws` for [`Mlp::backward`] and returns the network output `[batch, output_dim]`.
    /// Allocates only when `batch` exceeds every earlier batch seen by `ws`.
    pub fn forward<'w>(&self, input: &[f32], batch: usize, ws: &'w mut Workspace) -> &'w [f32] {
        assert_eq!(input.len(), batch * self.input_dim(), "input must be [batch, input_dim]");
        ws.prepare(self, batch);
        let n_layers = self.layers.len();
        for (i, l) in self.layers.iter().enumerate() {
            let (done, rest) = ws.acts.split_at_mut(i);
            let x: &[f32] = if i == 0 { input } else { &done[i - 1][..batch * l.fan_in] };
            let y = &mut rest[0][..batch * l.fan_out];
            linear_forward(x, batch, *l, &self.params[l.w..l.b], y);
            let bias = &self.params[l.b..l.b + l.fan_out];
            match (i + 1 == n_layers, self.output) {
                (false, _) => bias_relu(y, bias),
                (true, Activation::Identity) => bias_add(y, bias),
                (true, Activation::Tanh) => {
                    for row in y.chunks_exact_mut(l.fan_out) {
                        for (v, &b) in row.iter_mut().zip(bias) {
                            *v = (*v + b).tanh();
                        }
                    }
                }
            }
        }
        &ws.acts[n_layers - 1][..batch * self.output_dim()]
    }

    /// Inference convenience: a forward pass into a fresh vector (allocates; use
    /// [`Mlp::forward`] with a kept [`Workspace`] in hot loops).
    pub fn predict(&self, input: &[f32], batch: usize) -> Vec<f32> {
        let mut ws = Workspace::new(self, batch);
        self.forward(input, batch, &mut ws).to_vec()
    }

    /// Backward pass for the batch of the last [`Mlp::forward`] on `ws`, which must have been run
    /// on this same `input`. `grad_output` is dLoss/dOutput (`[batch, output_dim]`).
    ///
    /// * `param_grads` (length [`Mlp::num_params`], layout of [`Mlp::parameters`]) is
    ///   **overwritten** with dLoss/dParams; pass `None` to skip the weight products when only
    ///   the input gradient is wanted (the actor update differentiates Q through the critic).
    /// * `grad_input` (`[batch, input_dim]`) is overwritten with dLoss/dInput when given.
    pub fn backward(
        &self,
        ws: &mut Workspace,
        input: &[f32],
        grad_output: &[f32],
        mut param_grads: Option<&mut [f32]>,
        grad_input: Option<&mut [f32]>,
    ) {
        let batch = ws.batch;
        let n_layers = self.layers.len();
        assert_eq!(input.len(), batch * self.input_dim(), "input must be [batch, input_dim]");
        assert_eq!(grad_output.len(), batch * self.output_dim(), "grad_output must be [batch, output_dim]");
        if let Some(g) = param_grads.as_deref() {
            assert_eq!(g.len(), self.params.len(), "param_grads must have num_params() values");
        }
        if let Some(g) = grad_input.as_deref() {
            assert_eq!(g.len(), batch * self.input_dim(), "grad_input must be [batch, input_dim]");
        }

        // delta_L = dLoss/d(pre-activation of the last layer).
        {
            let out_len = batch * self.output_dim();
            let y = &ws.acts[n_layers - 1][..out_len];
            let d = &mut ws.deltas[n_layers - 1][..out_len];
            match self.output {
                Activation::Identity => d.copy_from_slice(grad_output),
                Activation::Tanh => {
                    for ((d, &g), &y) in d.iter_mut().zip(grad_output).zip(y) {
                        *d = g * (1.0 - y * y);
                    }
                }
            }
        }

        let mut grad_input = grad_input;
        for i in (0..n_layers).rev() {
            let l = self.layers[i];
            let (lower, upper) = ws.deltas.split_at_mut(i);
            let delta = &upper[0][..batch * l.fan_out];
            let x: &[f32] = if i == 0 { input } else { &ws.acts[i - 1][..batch * l.fan_in] };

            if let Some(g) = param_grads.as_deref_mut() {
                // dW[out, in] = delta^T X: delta is [batch, out], so delta^T has strides (1, out).
                linear_grad_w(delta, x, batch, l, &mut g[l.w..l.b]);
                col_sum(&mut g[l.b..l.b + l.fan_out], delta);
            }

            let w = &self.params[l.w..l.b];
            if i > 0 {
                // delta_{i-1} = (delta_i W_i) * relu'(h_{i-1}); relu' is h > 0 on the kept output.
                let prev = &mut lower[i - 1][..batch * l.fan_in];
                linear_grad_x(delta, w, batch, l, prev);
                relu_mask(prev, x);
            } else if let Some(gi) = grad_input.as_deref_mut() {
                linear_grad_x(delta, w, batch, l, gi);
            }
        }
    }
}

/// Activations and back-propagated errors of one [`Mlp`] for one batch, reused across calls so
/// that training does not allocate per update.
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    /// Rows of the last forward pass.
    batch: usize,
    /// Rows the buffers can hold.
    capacity: usize,
    /// Per layer: its output after the activation, `[capacity, fan_out]`.
    acts: Vec<Vec<f32>>,
    /// Per layer: dLoss/d(pre-activation), `[capacity, fan_out]`.
    deltas: Vec<Vec<f32>>,
}

impl Workspace {
    /// Buffers for `net` at up to `max_batch` rows (larger batches grow them on demand).
    pub fn new(net: &Mlp, max_batch: usize) -> Self {
        let mut ws = Self::default();
        ws.prepare(net, max_batch);
        ws
    }

    /// Rows of the last forward pass.
    pub fn batch(&self) -> usize {
        self.batch
    }

    /// Output of layer `i` (0-based; the last one is the network output) from the last forward.
    pub fn activation(&self, i: usize) -> &[f32] {
        let width = self.acts[i].len() / self.capacity.max(1);
        &self.acts[i][..self.batch * width]
    }

    fn prepare(&mut self, net: &Mlp, batch: usize) {
        let n = net.layers.len();
        let shape_ok = self.acts.len() == n
            && net.layers.iter().zip(&self.acts).all(|(l, a)| a.len() == self.capacity * l.fan_out);
        if !shape_ok || batch > self.capacity {
            let cap = batch.max(if shape_ok { self.capacity } else { 0 });
            self.acts = net.layers.iter().map(|l| vec![0.0; cap * l.fan_out]).collect();
            self.deltas = net.layers.iter().map(|l| vec![0.0; cap * l.fan_out]).collect();
            self.capacity = cap;
        }
        self.batch = batch;
    }
}

/// Polyak averaging on flat slices: `target = tau * online + (1 - tau) * target`.
pub fn soft_update(target: &mut [f32], online: &[f32], tau: f32) {
    assert_eq!(target.len(), online.len());
    polyak(target, online, tau);
}

/// Adam with PyTorch's semantics (`torch.optim.Adam`, no weight decay, no amsgrad):
/// `m = b1 m + (1-b1) g`, `v = b2 v + (1-b2) g^2`,
/// `p -= lr / (1 - b1^t) * m / (sqrt(v) / sqrt(1 - b2^t) + eps)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Adam {
    /// Learning rate.
    pub lr: f32,
    /// Decay of the first moment (PyTorch default 0.9).
    pub beta1: f32,
    /// Decay of the second moment (PyTorch default 0.999).
    pub beta2: f32,
    /// Added to the bias-corrected root of the second moment (PyTorch default 1e-8).
    pub eps: f32,
    m: Vec<f32>,
    v: Vec<f32>,
    t: u64,
}

impl Adam {
    /// Fresh state for `num_params` parameters with PyTorch's default betas and eps.
    pub fn new(num_params: usize, lr: f32) -> Self {
        Self { lr, beta1: 0.9, beta2: 0.999, eps: 1e-8, m: vec![0.0; num_params], v: vec![0.0; num_params], t: 0 }
    }

    /// Steps taken so far (PyTorch's `state['step']`).
    pub fn step_count(&self) -> u64 {
        self.t
    }

    /// First-moment estimates (`exp_avg`), in parameter order.
    pub fn first_moment(&self) -> &[f32] {
        &self.m
    }

    /// Second-moment estimates (`exp_avg_sq`), in parameter order.
    pub fn second_moment(&self) -> &[f32] {
        &self.v
    }

    /// Restores a saved state (moments and step count), for resuming training.
    pub fn set_state(&mut self, m: &[f32], v: &[f32], step: u64) -> Result<(), NnError> {
        if m.len() != self.m.len() || v.len() != self.v.len() {
            return Err(NnError(format!("Adam state: expected {} values per moment", self.m.len())));
        }
        self.m.copy_from_slice(m);
        self.v.copy_from_slice(v);
        self.t = step;
        Ok(())
    }

    /// One update of `params` from `grads`, in the order of operations of PyTorch's
    /// single-tensor Adam (bias corrections in f64, like its Python floats).
    pub fn step(&mut self, params: &mut [f32], grads: &[f32]) {
        assert_eq!(params.len(), self.m.len(), "Adam built for a different parameter count");
        assert_eq!(grads.len(), self.m.len(), "gradient length differs from parameter count");
        self.t += 1;
        let t = self.t as i32;
        let bc1 = 1.0 - (self.beta1 as f64).powi(t);
        let bc2 = 1.0 - (self.beta2 as f64).powi(t);
        let step_size = (self.lr as f64 / bc1) as f32;
        let bc2_sqrt = bc2.sqrt() as f32;
        adam_kernel(params, grads, &mut self.m, &mut self.v, self.beta1, self.beta2, self.eps, step_size, bc2_sqrt);
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::{Activation, Adam, Mlp, Workspace, gemm, soft_update};
    use rand::RngExt;
    use rand::SeedableRng;
    use rand::rngs::StdRng;

    /// Loss = sum_i c_i * out_i for fixed random c, so dLoss/dOut = c. Computed in f64 from the
    /// f32 outputs, which keeps the finite differences clean.
    fn loss(net: &Mlp, x: &[f32], batch: usize, c: &[f32]) -> f64 {
        net.predict(x, batch).iter().zip(c).map(|(&o, &c)| o as f64 * c as f64).sum()
    }

    fn check_grads(output: Activation) {
        // Multi-output (sgemm path) and single-output (the critic-head path) last layers; the
        // 11-wide hidden layer exercises the head kernels' remainder loop.
        check_grads_sizes(&[5, 7, 6, 3], output);
        check_grads_sizes(&[5, 11, 1], output);
    }

    fn check_grads_sizes(sizes: &[usize], output: Activation) {
        let mut rng = StdRng::seed_from_u64(7);
        let net = Mlp::new(sizes, output, &mut rng);
        let batch = 4;
        let (n_in, n_out) = (sizes[0], *sizes.last().unwrap());
        let x: Vec<f32> = (0..batch * n_in).map(|_| rng.random_range(-1.0..1.0)).collect();
        let c: Vec<f32> = (0..batch * n_out).map(|_| rng.random_range(-1.0..1.0)).collect();

        let mut ws = Workspace::new(&net, batch);
        net.forward(&x, batch, &mut ws);
        let mut g = vec![0.0; net.num_params()];
        let mut gx = vec![0.0; x.len()];
        net.backward(&mut ws, &x, &c, Some(&mut g), Some(&mut gx));

        let h = 1e-2f32;
        let close = |a: f64, n: f64, what: &str| {
            let tol = 2e-3 + 2e-2 * n.abs().max(a.abs());
            assert!((a - n).abs() <= tol, "{what}: analytic {a} vs numeric {n}");
        };
        for i in 0..net.num_params() {
            let mut p = net.clone();
            p.params[i] += h;
            let up = loss(&p, &x, batch, &c);
            p.params[i] -= 2.0 * h;
            let down = loss(&p, &x, batch, &c);
            close(g[i] as f64, (up - down) / (2.0 * h as f64), &format!("param {i}"));
        }
        for i in 0..x.len() {
            let mut xp = x.clone();
            xp[i] += h;
            let up = loss(&net, &xp, batch, &c);
            xp[i] -= 2.0 * h;
            let down = loss(&net, &xp, batch, &c);
            close(gx[i] as f64, (up - down) / (2.0 * h as f64), &format!("input {i}"));
        }
        // Without parameter gradients the input gradient must be identical.
        net.forward(&x, batch, &mut ws);
        let mut gx2 = vec![0.0; x.len()];
        net.backward(&mut ws, &x, &c, None, Some(&mut gx2));
        assert_eq!(gx, gx2);
    }

    #[test]
    fn gradients_match_finite_differences_identity() {
        check_grads(Activation::Identity);
    }

    #[test]
    fn gradients_match_finite_differences_tanh() {
        check_grads(Activation::Tanh);
    }

    #[test]
    fn init_follows_pytorch_bounds() {
        let mut rng = StdRng::seed_from_u64(1);
        let net = Mlp::new(&[16, 64, 4], Activation::Identity, &mut rng);
        for (name, shape, vals) in net.named_parameters() {
            let fan_in = if name.starts_with("l1") { 16.0f32 } else { 64.0 };
            let bound = 1.0 / fan_in.sqrt();
            assert!(vals.iter().all(|v| v.abs() <= bound), "{name} out of bounds");
            assert_eq!(vals.len(), shape.iter().product::<usize>());
            // Uniform on (-b, b): with many draws the largest magnitude comes near the bound.
            if vals.len() >= 64 {
                let max = vals.iter().fold(0.0f32, |m, v| m.max(v.abs()));
                assert!(max > 0.9 * bound, "{name}: max {max}, bound {bound}");
            }
        }
    }

    #[test]
    fn forward_matches_naive_loop() {
        let mut rng = StdRng::seed_from_u64(3);
        let net = Mlp::new(&[3, 4, 2], Activation::Tanh, &mut rng);
        let x = [0.5f32, -1.0, 2.0, 0.1, 0.2, -0.3];
        let out = net.predict(&x, 2);
        let p = net.parameters();
        let (w1, b1, w2, b2) = (&p[0..12], &p[12..16], &p[16..24], &p[24..26]);
        for r in 0..2 {
            let h: Vec<f32> =
                (0..4).map(|o| ((0..3).map(|i| w1[o * 3 + i] * x[r * 3 + i]).sum::<f32>() + b1[o]).max(0.0)).collect();
            for o in 0..2 {
                let y = ((0..4).map(|i| w2[o * 4 + i] * h[i]).sum::<f32>() + b2[o]).tanh();
                assert!((y - out[r * 2 + o]).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn adam_matches_hand_computed_two_steps() {
        // One parameter p0 = 1, lr 0.1, gradients 0.5 then -1.0.
        // Step 1: m = 0.05, v = 0.00025, m_hat = 0.5, v_hat = 0.25 -> p = 1 - 0.1 * 0.5 / 0.5 = 0.9.
        // Step 2: m = 0.9*0.05 + 0.1*(-1) = -0.055; v = 0.999*0.00025 + 0.001 = 0.00124975;
        //   m_hat = -0.055 / 0.19 = -0.289473..., v_hat = 0.00124975 / 0.001999 = 0.625187...;
        //   p = 0.9 + 0.1 * 0.289473 / 0.790688 = 0.936610...
        let mut adam = Adam::new(1, 0.1);
        let mut p = [1.0f32];
        adam.step(&mut p, &[0.5]);
        assert!((p[0] - 0.9).abs() < 1e-6, "{}", p[0]);
        adam.step(&mut p, &[-1.0]);
        let m_hat = -0.055f64 / 0.19;
        let v_hat = 0.00124975f64 / (1.0 - 0.999f64 * 0.999);
        let want = 0.9 - 0.1 * m_hat / (v_hat.sqrt() + 1e-8);
        assert!((p[0] as f64 - want).abs() < 1e-6, "{} vs {want}", p[0]);
        assert!((want - 0.936610).abs() < 1e-5);
        assert_eq!(adam.step_count(), 2);
    }

    #[test]
    fn soft_update_formula() {
        let mut t = [1.0f32, -2.0, 0.0];
        soft_update(&mut t, &[3.0, 2.0, 10.0], 0.25);
        assert_eq!(t, [1.5, -1.0, 2.5]);
    }

    #[test]
    fn named_parameters_round_trip() {
        let mut rng = StdRng::seed_from_u64(9);
        let a = Mlp::new(&[4, 8, 2], Activation::Tanh, &mut rng);
        let mut b = Mlp::zeros(&[4, 8, 2], Activation::Tanh);
        let named = a.named_parameters();
        let names: Vec<&str> = named.iter().map(|t| t.0.as_str()).collect();
        assert_eq!(names, ["l1.weight", "l1.bias", "l2.weight", "l2.bias"]);
        assert_eq!(named[0].1, vec![8, 4]);
        for (name, shape, values) in &named {
            b.load_parameter(name, shape, values).unwrap();
        }
        assert_eq!(a, b);
        assert!(b.load_parameter("l1.weight", &[4, 8], &[0.0; 32]).is_err());
        assert!(b.load_parameter("l3.bias", &[2], &[0.0; 2]).is_err());
    }

    #[test]
    fn workspace_grows_and_reuses() {
        let mut rng = StdRng::seed_from_u64(2);
        let net = Mlp::new(&[2, 3, 1], Activation::Identity, &mut rng);
        let mut ws = Workspace::new(&net, 1);
        let x: Vec<f32> = (0..10).map(|i| i as f32 * 0.1).collect();
        let big = net.forward(&x, 5, &mut ws).to_vec();
        let small = net.forward(&x[..4], 2, &mut ws).to_vec();
        assert_eq!(&big[..2], &small[..]);
        assert_eq!(ws.batch(), 2);
    }

    /// Raw sgemm throughput on the layer shapes of a TD3 update (run with
    /// `cargo test --release -p agent --lib gemm_throughput -- --ignored --nocapture`).
    #[test]
    #[ignore]
    fn gemm_throughput() {
        for &(m, k, n) in &[(256, 256, 256), (128, 256, 256), (256, 32, 256), (256, 256, 1)] {
            let a = vec![0.5f32; m * k];
            let b = vec![0.25f32; k * n];
            let mut c = vec![0.0f32; m * n];
            let iters = (2e9 / (2.0 * (m * k * n) as f64)) as usize + 1;
            let t = std::time::Instant::now();
            for _ in 0..iters {
                gemm(m, k, n, &a, k, 1, &b, n, 1, 0.0, &mut c, n);
            }
            let s = t.elapsed().as_secs_f64();
            eprintln!("{m}x{k}x{n}: {:.1} GFLOP/s", 2.0 * (m * k * n * iters) as f64 / s / 1e9);
        }
    }
}
