"""HOME-lab: HOME (Heatmap Output for future Motion Estimation) as a Lightning + Hydra framework."""

from home_lab.config import register_resolvers

register_resolvers()
