"""Memory budget of a bake: what the dense matrix and the elements need, what this machine has, and
a clear SceneTooLarge before any of it is allocated."""
import os

from ..errors import SceneTooLarge

#: Bytes per matrix element that a bake holds at its peak, by solver: F (float32) plus a float32
#: workspace while finalising; the direct solver adds a float64 system matrix, southwell a
#: transposed copy (contiguous columns for shooting).
PEAK_BYTES_PER_ENTRY = {"direct": 4 + 4 + 8, "southwell": 4 + 4 + 4}
DEFAULT_PEAK_BYTES = 4 + 4


def available_memory():
    """Bytes of memory available to this process now (MemAvailable on Linux), or None."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def estimate_memory(n_patches, solver="gauss_seidel"):
    """Peak bytes of the dense transport for n_patches (plus a fixed 200 MB for everything else)."""
    per = PEAK_BYTES_PER_ENTRY.get(solver, DEFAULT_PEAK_BYTES)
    return int(per * n_patches * n_patches + 200e6)


def memory_cap(max_memory=None):
    """Bytes a bake may allocate: max_memory, or by default 80% of the memory available now (None
    when unknown)."""
    if max_memory is not None:
        return max_memory
    avail = available_memory()
    return None if avail is None else 0.8 * avail


def check_memory(n_patches, solver, max_memory=None):
    """Raise SceneTooLarge before allocating when the dense matrix would not fit.

    max_memory: bytes allowed; default 80% of the memory available now."""
    need = estimate_memory(n_patches, solver)
    max_memory = memory_cap(max_memory)
    if max_memory is not None and need > max_memory:
        raise SceneTooLarge(
            f"{n_patches} patches need about {need / 2**30:.1f} GiB for the dense form-factor matrix "
            f"(solver {solver!r}), but only {max_memory / 2**30:.1f} GiB may be used; "
            f"increase patch_size (patch count falls with its square) or bake fewer objects")
    return need


#: Bytes a bake holds per element at its peak: corners, normals, areas, patch maps, two float32
#: triangles for Embree and their BVH, the gather's spatial index.
ELEMENT_BYTES = 1200


def check_elements(n_elements, max_memory=None):
    """Raise SceneTooLarge before cutting the faces into n_elements pieces that would not fit."""
    need = int(ELEMENT_BYTES * n_elements + 200e6)
    max_memory = memory_cap(max_memory)
    if max_memory is not None and need > max_memory:
        raise SceneTooLarge(
            f"cutting the faces into pieces of the patch size gives about {n_elements} elements, which need "
            f"about {need / 2**30:.1f} GiB, but only {max_memory / 2**30:.1f} GiB may be used; "
            "increase patch_size (the count falls with its square) or bake fewer objects")
    return need
