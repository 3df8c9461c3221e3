"""bench/corpus: user-style scenes (scenes.py), their cached Cycles references (refs.py, refs/), the
runner behind `make corpus` (run.py). Import as `corpus` with bench/ on sys.path (see _path.py)."""
