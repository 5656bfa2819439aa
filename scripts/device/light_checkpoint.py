"""Write a light copy of a training checkpoint: networks, optimizers, normalizers, iteration, RNG.

    python scripts/device/light_checkpoint.py RUN/model_500.pt OUT/model_light.pt
The full checkpoint also carries every world's simulator state, observations and history (tens of MB
at 4096 worlds, over the 16 MB a file may bring back from the GPU machine); `scripts/train.py --resume`
accepts the light one and continues training, though not bit-exactly (the envs restart).
"""

import sys

import torch

if __name__ == "__main__":
    src, dst = sys.argv[1:3]
    ckpt = torch.load(src, map_location="cpu", weights_only=False)
    ckpt["env"], ckpt["obs_history"], ckpt["obs"] = None, None, {}
    torch.save(ckpt, dst)
