"""Run pytest, then leave without the interpreter's teardown.

bpy 4.2 as a Python module can crash with a segmentation fault while Python shuts down, after every
test has run and reported; exiting with os._exit keeps pytest's own exit status instead."""
import os
import sys

import pytest

code = pytest.main(sys.argv[1:])
sys.stdout.flush()
sys.stderr.flush()
os._exit(int(code))
