//! The β-VAE's reconstruction term as one candle custom op: the binary cross-entropy of
//! targets in [0, 1] against logits, summed over each image, in its stable form
//! `max(l, 0) − l·x + ln(1 + e^−|l|)`, with the gradient `σ(l) − x` in one pass. As a chain
//! of candle's elementwise ops it took ten passes forward and more back over every pixel
//! of the batch (candle's own loss is unstable and averages).

use candle_core::{CpuStorage, CustomOp2, Layout, Result, Shape, Tensor, bail};
use rayon::prelude::*;

/// Binary cross-entropy of targets `x` in [0, 1] against `logits` (same shape, `N × …`),
/// summed over each image: `N` values.
pub fn bce_with_logits_per_image(logits: &Tensor, x: &Tensor) -> Result<Tensor> {
    logits
        .contiguous()?
        .apply_op2(&x.contiguous()?, PerImageBce)
}

struct PerImageBce;

/// The f32 data of a contiguous argument, and its images' count and size.
fn images<'a>(s: &'a CpuStorage, l: &Layout, what: &str) -> Result<(&'a [f32], usize, usize)> {
    let v = super::conv_ops::data(s, l, what)?;
    let n = *l.shape().dims().first().unwrap_or(&0);
    let per = l.shape().elem_count() / n.max(1);
    Ok((v, n, per.max(1)))
}

fn loss(l: f32, x: f32) -> f32 {
    l.max(0.0) - l * x + (-l.abs()).exp().ln_1p()
}

impl CustomOp2 for PerImageBce {
    fn name(&self) -> &'static str {
        "rivernav-bce-per-image"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        if l1.shape() != l2.shape() {
            bail!(
                "bce: logits {:?} against targets {:?}",
                l1.shape(),
                l2.shape()
            );
        }
        let ((l, n, per), (x, _, _)) = (images(s1, l1, "logits")?, images(s2, l2, "targets")?);
        let sums: Vec<f32> = l
            .par_chunks(per)
            .zip(x.par_chunks(per))
            .map(|(l, x)| {
                l.iter()
                    .zip(x)
                    .map(|(&l, &x)| f64::from(loss(l, x)))
                    .sum::<f64>() as f32
            })
            .collect();
        Ok((CpuStorage::F32(sums), Shape::from(n)))
    }

    fn bwd(
        &self,
        logits: &Tensor,
        x: &Tensor,
        _: &Tensor,
        grad: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>)> {
        let dl = logits.apply_op2_no_bwd(x, &Gradient(grad.to_vec1::<f32>()?))?;
        Ok((Some(dl), None))
    }
}

/// `(logits, targets) → (σ(l) − x) · g_i` for image `i`'s upstream gradient `g_i`.
struct Gradient(Vec<f32>);

impl CustomOp2 for Gradient {
    fn name(&self) -> &'static str {
        "rivernav-bce-per-image-grad"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let ((l, n, per), (x, _, _)) = (images(s1, l1, "logits")?, images(s2, l2, "targets")?);
        if self.0.len() != n {
            bail!("bce: {} upstream gradients for {n} images", self.0.len());
        }
        let mut d = vec![0.0; l.len()];
        d.par_chunks_mut(per)
            .zip(l.par_chunks(per).zip(x.par_chunks(per)))
            .zip(&self.0)
            .for_each(|((d, (l, x)), &g)| {
                for ((d, &l), &x) in d.iter_mut().zip(l).zip(x) {
                    *d = (1.0 / (1.0 + (-l).exp()) - x) * g;
                }
            });
        Ok((CpuStorage::F32(d), l1.shape().clone()))
    }
}

#[cfg(test)]
mod tests {
    use candle_core::{Device, Var};

    use super::*;

    #[test]
    fn the_loss_and_its_gradient_equal_candles_chain_of_ops() -> Result<()> {
        let dev = Device::Cpu;
        let v: Vec<f32> = (0..2 * 3 * 5)
            .map(|i| ((i * 37 % 29) as f32 - 14.0) * 1.3)
            .collect();
        let logits = Var::from_tensor(&Tensor::from_vec(v, (2, 3, 5), &dev)?)?;
        let x = Tensor::from_vec(
            (0..30).map(|i| (i % 7) as f32 / 6.0).collect(),
            (2, 3, 5),
            &dev,
        )?;
        let l = logits.as_tensor();
        let tail = (l.abs()?.neg()?.exp()? + 1.0)?.log()?;
        let chain = ((l.relu()? - (l * &x)?)? + tail)?.flatten_from(1)?.sum(1)?;
        let ours = bce_with_logits_per_image(l, &x)?;
        let diff = (&ours - &chain)?.abs()?.max(0)?.to_scalar::<f32>()?;
        assert!(diff < 1e-4, "losses differ by {diff}");
        let weights = Tensor::new(&[0.5f32, -2.0], &dev)?;
        let g_ours = (ours * &weights)?.sum_all()?.backward()?;
        let g_chain = (chain * &weights)?.sum_all()?.backward()?;
        let (a, b) = (
            g_ours.get(&logits).expect("ours"),
            g_chain.get(&logits).expect("chain"),
        );
        let diff = (a - b)?.abs()?.flatten_all()?.max(0)?.to_scalar::<f32>()?;
        assert!(diff < 1e-5, "gradients differ by {diff}");
        Ok(())
    }
}
