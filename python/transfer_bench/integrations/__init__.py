"""Other RL libraries through the benchmark's procedures: ``sb3`` (Stable-Baselines3)."""
