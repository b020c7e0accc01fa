"""What the two hosts on LeRobot's PaliGemma backbone share (pi0, pi05): sized backbones and the split pass."""
