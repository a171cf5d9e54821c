#!/usr/bin/env python3
"""The peer framework's CPU training of rivernav's β-VAE, for `rivernav bench train-vae`.

The same network as `src/nets/vae.rs` (four 4×4 stride-2 convolutions 32-32-64-64, a
1024 → 256 layer, a 64-d latent, the mirrored decoder), the same objective (per-image
summed BCE from logits + β·KL, β = 10, batch mean), AdamW (lr 1e-3, weight decay 1e-4),
batch 64, on synthetic 64×64 images. Prints one JSON line: images per second over the
timed epochs, the framework and its version, and the threads.

    python tools/vae_training_peer.py --images 2048 --epochs 3 --threads 2
"""
import argparse
import json
import time

import torch
from torch import nn
import torch.nn.functional as F


class BetaVae(nn.Module):
    def __init__(self, channels=(32, 32, 64, 64), hidden=256, latent=64):
        super().__init__()
        enc, c_in = [], 3
        for c in channels:
            enc += [nn.Conv2d(c_in, c, 4, stride=2, padding=1), nn.ReLU()]
            c_in = c
        self.enc = nn.Sequential(*enc)
        self.flat = channels[3] * 4 * 4
        self.fc = nn.Linear(self.flat, hidden)
        self.mu = nn.Linear(hidden, latent)
        self.logvar = nn.Linear(hidden, latent)
        self.fc1 = nn.Linear(latent, hidden)
        self.fc2 = nn.Linear(hidden, self.flat)
        outs = list(reversed(channels))[1:] + [3]
        dec, c_in = [], channels[3]
        for i, c in enumerate(outs):
            dec.append(nn.ConvTranspose2d(c_in, c, 4, stride=2, padding=1))
            if i < len(outs) - 1:
                dec.append(nn.ReLU())
            c_in = c
        self.dec = nn.Sequential(*dec)
        self.channels = channels

    def loss(self, x, noise, beta=10.0):
        h = F.relu(self.fc(self.enc(x).flatten(1)))
        mu, logvar = self.mu(h), self.logvar(h)
        z = mu + torch.exp(0.5 * logvar) * noise
        h = F.relu(self.fc2(F.relu(self.fc1(z))))
        logits = self.dec(h.view(-1, self.channels[3], 4, 4))
        recon = F.binary_cross_entropy_with_logits(logits, x, reduction="none")
        recon = recon.flatten(1).sum(1).mean()
        kl = (0.5 * (logvar.exp() + mu.pow(2) - 1.0 - logvar).sum(1)).mean()
        return recon + beta * kl


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--images", type=int, default=2048)
    p.add_argument("--epochs", type=int, default=3, help="timed epochs, after one warm-up")
    p.add_argument("--batch", type=int, default=64)
    p.add_argument("--threads", type=int, default=2)
    a = p.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(0)
    x_all = torch.rand(a.images, 3, 64, 64)
    model = BetaVae()
    opt = torch.optim.AdamW(model.parameters(), lr=1e-3, weight_decay=1e-4)

    def epoch():
        for i in range(0, a.images, a.batch):
            x = x_all[i : i + a.batch]
            loss = model.loss(x, torch.randn(x.shape[0], 64))
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()

    epoch()
    start = time.perf_counter()
    for _ in range(a.epochs):
        epoch()
    seconds = time.perf_counter() - start
    print(json.dumps({
        "framework": f"PyTorch {torch.__version__}",
        "threads": a.threads,
        "batch": a.batch,
        "images_per_s": a.images * a.epochs / seconds,
    }))


if __name__ == "__main__":
    main()
