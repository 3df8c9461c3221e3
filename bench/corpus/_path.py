"""sys.path for the corpus scripts run as files (python bench/corpus/x.py): bench/ first, so that
`import refs` / `import scenes` are bench/refs.py and bench/scenes.py and `corpus` is this package,
and this folder itself removed (its refs.py and scenes.py would shadow bench's)."""
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
BENCH = os.path.dirname(HERE)
ROOT = os.path.dirname(BENCH)


def setup():
    sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.getcwd()) != HERE]
    for p in (ROOT, BENCH):
        if p in sys.path:
            sys.path.remove(p)
    sys.path.insert(0, ROOT)
    sys.path.insert(0, BENCH)
