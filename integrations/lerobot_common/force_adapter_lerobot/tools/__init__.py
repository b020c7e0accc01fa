"""The shared layer's command-line tools: dataset conversion and force windows, the offline tokenizer builder,
and the loopback policy server."""
