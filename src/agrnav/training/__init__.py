"""Training, evaluation and export of the scene-completion networks."""
