//! AdamW (Loshchilov and Hutter 2019) as candle-nn's `AdamW` computes it, in one in-place
//! pass per variable instead of fifteen allocating tensor ops: the same f32 operations in
//! the same order, so training gives the same weights bit for bit, a few per cent faster.

use std::cell::RefCell;

use candle_core::backprop::GradStore;
use candle_core::{CpuStorage, InplaceOp2, Layout, Result, Var, bail};
use candle_nn::{Optimizer, ParamsAdamW};
use rayon::prelude::*;

use super::conv_ops::data;

/// A variable with its first and second moments.
struct Moments {
    var: Var,
    m: Vec<f32>,
    v: Vec<f32>,
}

/// AdamW with decoupled weight decay, candle-nn's defaults and update.
pub struct AdamW {
    vars: Vec<Moments>,
    step_t: usize,
    params: ParamsAdamW,
}

impl Optimizer for AdamW {
    type Config = ParamsAdamW;

    fn new(vars: Vec<Var>, params: ParamsAdamW) -> Result<Self> {
        if let Some(v) = vars.iter().find(|v| v.dtype() != candle_core::DType::F32) {
            bail!("adamw: f32 variables only, got {:?}", v.dtype());
        }
        let vars = vars
            .into_iter()
            .map(|var| {
                let n = var.elem_count();
                Moments {
                    var,
                    m: vec![0.0; n],
                    v: vec![0.0; n],
                }
            })
            .collect();
        Ok(Self {
            vars,
            step_t: 0,
            params,
        })
    }

    fn step(&mut self, grads: &GradStore) -> Result<()> {
        self.step_t += 1;
        let p = &self.params;
        let t = self.step_t as i32;
        let step = Constants {
            beta1: p.beta1 as f32,
            one_minus_beta1: (1.0 - p.beta1) as f32,
            beta2: p.beta2 as f32,
            one_minus_beta2: (1.0 - p.beta2) as f32,
            scale_m: (1.0 / (1.0 - p.beta1.powi(t))) as f32,
            scale_v: (1.0 / (1.0 - p.beta2.powi(t))) as f32,
            decay: (1.0 - p.lr * p.weight_decay) as f32,
            eps: p.eps as f32,
            lr: p.lr as f32,
        };
        for Moments { var, m, v } in &mut self.vars {
            let Some(g) = grads.get(var.as_tensor()) else {
                continue;
            };
            let g = g.contiguous()?;
            let op = Update {
                step,
                moments: RefCell::new((m, v)),
            };
            var.as_tensor().inplace_op2(&g, &op)?;
        }
        Ok(())
    }

    fn learning_rate(&self) -> f64 {
        self.params.lr
    }

    fn set_learning_rate(&mut self, lr: f64) {
        self.params.lr = lr;
    }
}

/// One step's constants, as candle-nn's tensor ops round them to f32.
#[derive(Debug, Clone, Copy)]
struct Constants {
    beta1: f32,
    one_minus_beta1: f32,
    beta2: f32,
    one_minus_beta2: f32,
    scale_m: f32,
    scale_v: f32,
    decay: f32,
    eps: f32,
    lr: f32,
}

impl Constants {
    /// The step for the weights `w`, their moments `m`, `v` and gradients `g`.
    fn apply(&self, w: &mut [f32], m: &mut [f32], v: &mut [f32], g: &[f32]) {
        let c = self;
        // Each line is one of candle-nn's tensor ops; `x * s + 0.0` is its `affine`.
        for (((w, m), v), &g) in w.iter_mut().zip(m.iter_mut()).zip(v.iter_mut()).zip(g) {
            *m = (*m * c.beta1 + 0.0) + (g * c.one_minus_beta1 + 0.0);
            *v = (*v * c.beta2 + 0.0) + ((g * g) * c.one_minus_beta2 + 0.0);
            let m_hat = *m * c.scale_m + 0.0;
            let v_hat = *v * c.scale_v + 0.0;
            let decayed = *w * c.decay + 0.0;
            let adjusted = m_hat / (v_hat.sqrt() * 1.0 + c.eps);
            *w = decayed - (adjusted * c.lr + 0.0);
        }
    }
}

/// The update of one variable (the destination) from its gradient (the source), its
/// moments updated alongside.
struct Update<'a> {
    step: Constants,
    moments: RefCell<(&'a mut Vec<f32>, &'a mut Vec<f32>)>,
}

impl InplaceOp2 for Update<'_> {
    fn name(&self) -> &'static str {
        "adamw"
    }

    fn cpu_fwd(
        &self,
        dst: &mut CpuStorage,
        dst_l: &Layout,
        g: &CpuStorage,
        g_l: &Layout,
    ) -> Result<()> {
        let g = data(g, g_l, "gradient")?;
        let CpuStorage::F32(theta) = dst else {
            bail!("adamw: the variable must be f32");
        };
        let Some((a, b)) = dst_l.contiguous_offsets() else {
            bail!("adamw: the variable must be contiguous");
        };
        let theta = &mut theta[a..b];
        let mut moments = self.moments.borrow_mut();
        let (m, v) = &mut *moments;
        if theta.len() != g.len() || m.len() != g.len() {
            bail!(
                "adamw: {} weights, {} moments, {} gradients",
                theta.len(),
                m.len(),
                g.len()
            );
        }
        let c = self.step;
        // Each value on its own, so the chunks run on rayon's threads.
        const CHUNK: usize = 1 << 12;
        theta
            .par_chunks_mut(CHUNK)
            .zip(m.par_chunks_mut(CHUNK))
            .zip(v.par_chunks_mut(CHUNK))
            .zip(g.par_chunks(CHUNK))
            .for_each(|(((w, m), v), g)| c.apply(w, m, v, g));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Tensor};

    /// A few steps of both optimisers on the same quadratic give the same bits.
    #[test]
    fn steps_equal_candle_nns_adamw_bit_for_bit() -> Result<()> {
        let dev = Device::Cpu;
        let init: Vec<f32> = (0..1000)
            .map(|i| ((i * 37 % 101) as f32 - 50.0) / 7.0)
            .collect();
        let target = Tensor::new(
            (0..1000)
                .map(|i| (i % 13) as f32 * 0.3)
                .collect::<Vec<f32>>(),
            &dev,
        )?;
        let params = ParamsAdamW {
            lr: 0.01,
            weight_decay: 0.05,
            ..ParamsAdamW::default()
        };
        let ours = Var::new(init.as_slice(), &dev)?;
        let theirs = Var::new(init.as_slice(), &dev)?;
        let mut a = AdamW::new(vec![ours.clone()], params.clone())?;
        let mut b = candle_nn::AdamW::new(vec![theirs.clone()], params)?;
        for _ in 0..25 {
            let loss = |w: &Var| (w.as_tensor() - &target)?.sqr()?.sum_all();
            a.backward_step(&loss(&ours)?)?;
            b.backward_step(&loss(&theirs)?)?;
        }
        let (x, y) = (ours.to_vec1::<f32>()?, theirs.to_vec1::<f32>()?);
        assert!(x.iter().zip(&y).all(|(p, q)| p.to_bits() == q.to_bits()));
        assert_ne!(x, init, "the steps moved the weights");
        Ok(())
    }
}
