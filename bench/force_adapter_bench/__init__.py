"""force-adapter-bench: record experts, train every fusion with ``lerobot-train``, evaluate with ``lerobot-eval``.

The pipeline is driven by a plan (``plans/*.toml``) and resumes: a finished stage is never run
again, a training cut off continues from its last checkpoint, and every evaluated cell's small
result file, once written, counts as finished even on a fresh machine.
"""
