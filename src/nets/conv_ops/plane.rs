//! One layer's spatial sizes and the copies between images and patch matrices: im2col,
//! col2im and the stride-phase split that makes each kernel offset read contiguous runs.

use candle_core::{Result, Tensor, bail};

/// One kernel offset's outputs along each side whose input lies inside the image, and
/// the offset of the first one's input in the phase planes (`Plane::tap`).
type Tap = ((usize, usize), (usize, usize), usize);

/// Stride, padding and kernel side of one layer.
#[derive(Debug, Clone, Copy)]
pub(super) struct Geometry {
    pub(super) stride: usize,
    pub(super) pad: usize,
    pub(super) k: usize,
}

impl Geometry {
    pub(super) fn new(stride: usize, pad: usize, weight: &Tensor) -> Result<Self> {
        let (_, _, k, k2) = weight.dims4()?;
        if k != k2 || stride == 0 {
            bail!("conv_ops: kernel {k}×{k2}, stride {stride}: square kernels, stride ≥ 1 only");
        }
        Ok(Self { stride, pad, k })
    }

    /// The convolution's output side for an input side `n`.
    pub(super) fn conv_out(&self, n: usize) -> Result<usize> {
        match (n + 2 * self.pad).checked_sub(self.k) {
            Some(d) => Ok(d / self.stride + 1),
            None => bail!("conv_ops: input side {n} smaller than kernel {}", self.k),
        }
    }

    /// The transposed convolution's output side for an input side `n`.
    pub(super) fn transposed_out(&self, n: usize) -> Result<usize> {
        match ((n.max(1) - 1) * self.stride + self.k).checked_sub(2 * self.pad) {
            Some(d) if d > 0 => Ok(d),
            _ => bail!("conv_ops: transposed output of side {n} is empty"),
        }
    }
}

/// A convolution's spatial sizes: the image side (`c × h × w`) and the patch side
/// (`oh × ow` positions).
#[derive(Debug, Clone, Copy)]
pub(super) struct Plane {
    pub(super) g: Geometry,
    pub(super) c: usize,
    pub(super) h: usize,
    pub(super) w: usize,
    pub(super) oh: usize,
    pub(super) ow: usize,
}

impl Plane {
    pub(super) fn image_len(&self) -> usize {
        self.c * self.h * self.w
    }

    pub(super) fn rows(&self) -> usize {
        self.c * self.g.k * self.g.k
    }

    pub(super) fn positions(&self) -> usize {
        self.oh * self.ow
    }

    /// For kernel offset `kj`: the outputs `lo..hi` (of `outs`) whose input
    /// `o·stride + kj − pad` lies inside `0..side`, and the input of `lo`. Serves rows
    /// and columns alike.
    fn span(&self, kj: usize, outs: usize, side: usize) -> (usize, usize, usize) {
        let s = self.g.stride;
        let lo = self.g.pad.saturating_sub(kj).div_ceil(s);
        let hi = match (side + self.g.pad).checked_sub(kj + 1) {
            Some(last) => (last / s + 1).min(outs),
            None => 0,
        };
        let lo = lo.min(hi);
        (lo, hi, (lo * s + kj).saturating_sub(self.g.pad))
    }

    /// The side of one stride phase of the image: `ceil(h / s) × ceil(w / s)`.
    fn phase_side(&self) -> (usize, usize) {
        let s = self.g.stride;
        (self.h.div_ceil(s), self.w.div_ceil(s))
    }

    /// For kernel offsets `ki`, `kj`: the outputs along each side whose input lies inside
    /// the image (`span`), and where the first one's input lies in the phase planes:
    /// `(rows, columns, offset of the first input)`, an output row `oy` then reading
    /// `hi − lo` contiguous values from `offset + (oy − ylo)·phase width`.
    fn tap(&self, ki: usize, kj: usize) -> Tap {
        let s = self.g.stride;
        let (hp, wp) = self.phase_side();
        let (ylo, yhi, iy) = self.span(ki, self.oh, self.h);
        let (lo, hi, ix) = self.span(kj, self.ow, self.w);
        let phase = (iy % s) * s + ix % s;
        ((ylo, yhi), (lo, hi), (phase * hp + iy / s) * wp + ix / s)
    }

    /// `tap` for every kernel offset, row after row of the kernel.
    fn taps(&self) -> Vec<Tap> {
        let k = self.g.k;
        (0..k * k).map(|t| self.tap(t / k, t % k)).collect()
    }

    /// One channel `plane` (`h × w`) split into its `stride²` phases (`phases`: phase
    /// `ry·s + rx` holds the pixels at rows `ry + s·i`, columns `rx + s·j`), so that every
    /// kernel offset reads contiguous runs.
    fn split(&self, plane: &[f32], phases: &mut Vec<f32>) {
        let s = self.g.stride;
        let (hp, wp) = self.phase_side();
        phases.resize(s * s * hp * wp, 0.0);
        for (iy, line) in plane.chunks(self.w).enumerate() {
            let at = |rx: usize| (((iy % s) * s + rx) * hp + iy / s) * wp;
            if s == 2 {
                let (even, odd) = phases[at(0)..at(1) + wp].split_at_mut(hp * wp);
                let (pairs, rest) = line.as_chunks::<2>();
                for ((e, o), &[a, b]) in even.iter_mut().zip(odd.iter_mut()).zip(pairs) {
                    *e = a;
                    *o = b;
                }
                if let [last] = rest {
                    even[pairs.len()] = *last;
                    odd[pairs.len()] = 0.0;
                }
                continue;
            }
            for rx in 0..s {
                let dst = &mut phases[at(rx)..][..wp];
                for (d, v) in dst.iter_mut().zip(line.iter().skip(rx).step_by(s)) {
                    *d = *v;
                }
            }
        }
    }

    /// The inverse of `split`: `phases` written back into `plane`.
    fn merge(&self, phases: &[f32], plane: &mut [f32]) {
        let s = self.g.stride;
        let (hp, wp) = self.phase_side();
        for (iy, line) in plane.chunks_mut(self.w).enumerate() {
            let at = |rx: usize| (((iy % s) * s + rx) * hp + iy / s) * wp;
            if s == 2 {
                let (even, odd) = phases[at(0)..at(1) + wp].split_at(hp * wp);
                let (pairs, rest) = line.as_chunks_mut::<2>();
                let whole = pairs.len();
                for ((pair, &a), &b) in pairs.iter_mut().zip(even).zip(odd) {
                    *pair = [a, b];
                }
                if let [last] = rest {
                    *last = even[whole];
                }
                continue;
            }
            for rx in 0..s {
                let src = &phases[at(rx)..][..wp];
                for (d, v) in line.iter_mut().skip(rx).step_by(s).zip(src) {
                    *d = *v;
                }
            }
        }
    }

    /// `col` (`c·k·k × oh·ow`, rows `ld` apart) from one image `x` (`c × h × w`);
    /// `phases` is scratch.
    pub(super) fn im2col(&self, x: &[f32], col: &mut [f32], ld: usize, phases: &mut Vec<f32>) {
        let (k, n) = (self.g.k, self.positions());
        let taps = self.taps();
        for c in 0..self.c {
            self.split(&x[c * self.h * self.w..][..self.h * self.w], phases);
            for (t, &tap) in taps.iter().enumerate() {
                self.tap_row(tap, phases, &mut col[(c * k * k + t) * ld..][..n]);
            }
        }
    }

    /// One row of the patch matrix: the kernel offset `tap` read from the phase planes.
    fn tap_row(&self, ((ylo, yhi), (lo, hi), start): Tap, phases: &[f32], row: &mut [f32]) {
        let (ow, wp) = (self.ow, self.phase_side().1);
        if ylo == yhi || lo == hi {
            row.fill(0.0);
            return;
        }
        let (first, last) = (ylo * ow + lo, (yhi - 1) * ow + hi);
        row[..first].fill(0.0);
        row[last..].fill(0.0);
        if wp == ow {
            // Phase rows as wide as output rows: the run is one copy, then the few values
            // it put beside each row's edges go back to zero.
            row[first..last].copy_from_slice(&phases[start..][..last - first]);
            for oy in ylo..yhi - 1 {
                row[oy * ow + hi..(oy + 1) * ow + lo].fill(0.0);
            }
            return;
        }
        for oy in ylo..yhi {
            let out = &mut row[oy * ow..][..ow];
            out[..lo].fill(0.0);
            out[hi..].fill(0.0);
            out[lo..hi].copy_from_slice(&phases[start + (oy - ylo) * wp..][..hi - lo]);
        }
    }

    /// Adds `col` (`c·k·k × oh·ow`, rows `ld` apart) back into one image `x` (`c × h × w`),
    /// which it overwrites; `phases` is scratch.
    pub(super) fn col2im(&self, col: &[f32], ld: usize, x: &mut [f32], phases: &mut Vec<f32>) {
        let (k, n, ow) = (self.g.k, self.positions(), self.ow);
        let (hp, wp) = self.phase_side();
        let s = self.g.stride;
        let taps = self.taps();
        for c in 0..self.c {
            phases.clear();
            phases.resize(s * s * hp * wp, 0.0);
            for (t, &((ylo, yhi), (lo, hi), start)) in taps.iter().enumerate() {
                if lo == hi {
                    continue;
                }
                let row = &col[(c * k * k + t) * ld..][..n];
                for oy in ylo..yhi {
                    let dst = &mut phases[start + (oy - ylo) * wp..][..hi - lo];
                    for (d, v) in dst.iter_mut().zip(&row[oy * ow + lo..oy * ow + hi]) {
                        *d += v;
                    }
                }
            }
            self.merge(phases, &mut x[c * self.h * self.w..][..self.h * self.w]);
        }
    }
}
