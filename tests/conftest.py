import torch

torch.set_num_threads(1)  # 2-core machines: torch's default threading oversubscribes
