"""romexp's Hydra search path plugin (romexp_searchpath.py)."""
