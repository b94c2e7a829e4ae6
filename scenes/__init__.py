"""The built-in scenes (TOML files; ``generate.py`` writes them). Installed as ``radiosity.scenes``."""
