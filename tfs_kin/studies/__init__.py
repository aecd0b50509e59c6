"""Studies: follow (main job), linear (seed experiments), pitch (PA-10), sweep (many cases)."""
