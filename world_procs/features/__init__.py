"""The feature-learning tasks without reward: natural photographs (vision) and speech (audio)."""
