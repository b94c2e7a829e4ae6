"""Scoring radiosity solutions against path-traced references."""
