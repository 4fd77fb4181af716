"""Tasks as Gymnasium environments: episodic, reproducible by seed, on robomodel's Plants."""
