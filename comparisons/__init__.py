"""Scoring radiosity solutions against path-traced references. Installed as ``radiosity.comparisons``."""
