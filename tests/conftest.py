import os
import tempfile

# Offline by construction: nothing may come from the hub. The PaliGemma tokenizer pi0's processors
# ask for is built locally into this cache (tests/integrations/lerobot_pi0/offline_assets.py).
os.environ["HF_HUB_OFFLINE"] = "1"
os.environ.setdefault("HF_HUB_CACHE", tempfile.mkdtemp(prefix="force-adapter-hub-"))
os.environ.setdefault("HF_LEROBOT_HOME", tempfile.mkdtemp(prefix="force-adapter-lerobot-"))
os.environ.setdefault("WANDB_MODE", "disabled")

import torch

torch.set_num_threads(1)  # 2-core machines: torch's default threading oversubscribes
