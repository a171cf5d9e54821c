//! `rivernav export-onnx`: rivernav's e2e or vae network written as ONNX with its contract.

use std::path::PathBuf;

use clap::Args;
use rivernav::nets::write_onnx;
use rivernav::policy::{ControllerKind, network_as_onnx};

/// Flags of `export-onnx`.
#[derive(Debug, Args)]
pub struct ExportOnnxArgs {
    /// The network: e2e (the ResNet-8) or vae (the encoder's mean and the MLP head).
    #[arg(long, value_parser = super::learned_kind)]
    controller: ControllerKind,
    /// Weights instead of the shipped ones (for vae: the MLP head; its encoder
    /// `vae.safetensors` is taken from the same folder when there is one).
    #[arg(long)]
    weights: Option<PathBuf>,
    /// The ONNX file to write.
    #[arg(long)]
    out: PathBuf,
}

/// Runs `export-onnx`.
pub fn run(args: &ExportOnnxArgs) -> anyhow::Result<()> {
    let model = network_as_onnx(args.controller, args.weights.as_deref())?;
    write_onnx(&model, &args.out)?;
    println!(
        "{} → {} (fly it with: rivernav fly --controller onnx:{})",
        args.controller.name(),
        args.out.display(),
        args.out.display()
    );
    Ok(())
}
