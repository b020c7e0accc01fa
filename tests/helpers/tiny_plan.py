"""The tiny plan the end-to-end tests run through the real CLIs: seconds a stage, on 32 px images."""

TINY = """
name = "tiny"
tasks = ["press_pump"]
fusions = ["none", "fvlmoe"]
image_size = 32
[record]
episodes = 2
[train]
steps = 4
batch_size = 2
save_freq = 2
log_freq = 1
[train.policy]
vlm_width = 32
vlm_mlp_dim = 32
expert_width = 16
expert_mlp_dim = 32
depth = 1
head_dim = 4
vision_width = 16
vision_depth = 1
vision_mlp_dim = 16
vision_heads = 2
vision_patch_size = 8
image_resolution = [32, 32]
vocab_size = 32
chunk_size = 4
n_action_steps = 4
max_state_dim = 8
max_action_dim = 6
tokenizer_max_length = 12
num_inference_steps = 2
[eval]
episodes = 2
batch_size = 2
"""
