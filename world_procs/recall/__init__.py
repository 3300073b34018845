"""Worlds whose right action depends on what came before, not only on what the sensors show (cue)."""
