"""Data layer: sources (Argoverse 1, Argoverse 2, synthetic world), preprocessing cache,
dataset and datamodule. No model logic lives here."""
