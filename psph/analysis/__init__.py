"""Post-processing of a run's histories (no physics of the step, no parallel plumbing)."""
