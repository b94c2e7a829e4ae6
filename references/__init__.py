"""Mitsuba 3 path-traced references of the built-in scenes (see ``render.py``).

Installed as ``radiosity.references``.
"""
