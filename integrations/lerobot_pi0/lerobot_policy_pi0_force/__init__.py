"""LeRobot pi0 integration of force-adapter: the `PI0Host` and a pi0 whose sizes are config fields."""
