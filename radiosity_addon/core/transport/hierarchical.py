"""Hierarchical transport: sparse links from each patch to patches and to clusters of patches.

The clustered form factors (formfactors.clustered) send rays from every patch and record which patch
each one hits first. The dense transport keeps every pair (i, j) in a P x P matrix; this one keeps
links instead, at the level of a cluster tree that the receiver can afford:

- PatchTree (transport/tree.py): a binary tree over the patches of each connected region (an object never shares a
  cluster with another one). Patches are ordered by orientation class (the dominant axis of the
  normal, with its sign) and then along a Morton curve of their centroids, and every node holds a
  contiguous run of that order, halved at each level. A node knows its area, area-weighted
  centroid, bounding radius and normal coherence |sum A n| / sum A.
- Links: a ray hit of patch i on patch j is credited to the coarsest ancestor C of j that i may
  link to (the oracle): C lies in front of i and faces it, its radius is at most THETA times its
  gap to i, and its normals agree (coherence >= COHERENCE); otherwise a finer node, down to j. The
  link (i, C) carries F_iC, the share of i's rays that reach C, and transports the cluster's
  area-weighted mean radiosity (pull): H_i = sum over links F_iC * B_C. A far object of thousands
  of faces that faces i is one link.
- Refinement: after a solve, a cluster link whose error estimate F_iC * rho_i * spread_C (spread_C:
  the area-weighted deviation of B over C, per channel) exceeds REFINE_ERROR times the patch's
  radiosity is opened one level; the ray hits are kept, so links that do not change are reused and
  nothing is traced again. Passes repeat until no link opens (at most REFINE_PASSES).

Rows hold each patch's own hit fractions (1 for closed patches: no light is lost, the furnace holds
at every patch whatever the clustering) and are not symmetrised: reciprocity A_i F_iC = sum_{j in C}
A_j F_ji holds in expectation of the rays. Small emitters get exact columns and reciprocal rows as
on the dense path (light.selection.exact_columns). Memory and time grow with the number of links: at most
rays_per_patch per patch, far fewer where distant clusters gather many hits.

The solve (Jacobi or block Gauss-Seidel over the links, refinement between converged solves) is in
transport/link_solve.py.
"""
import numpy as np

from ..errors import InvalidScene
from ..light.selection import exact_columns
from ..scene.regions import regions
from ..solvers.monitor import Monitor
from ..util import threads
from ..util.arrays import unique_inverse
from .dense import row_targets
from .link_solve import refined_solve
from .tree import PatchTree

#: A cluster may take a link when its bounding radius is at most THETA times its gap to the receiver.
THETA = 0.15
#: ... and its normals agree: |sum A n| / sum A of its patches at least this.
COHERENCE = 0.9
#: A cluster link opens when F * rho * spread of B over the cluster exceeds this share of B_i.
REFINE_ERROR = 0.002
REFINE_PASSES = 3
#: Bytes per link (int32 row, int32 column, float32 value, and the aggregation's temporaries).
LINK_BYTES = 40
#: Rows per block of the block Gauss-Seidel sweep.
GS_BLOCK = 2048
GS_MIN_BLOCKS = 8
SOLVERS = ("jacobi", "gauss_seidel")


class LinkTransport:
    """Sparse links (row i, node C, F_iC) over a PatchTree, as an operator: the interface of
    transport.dense.Transport (matvec, row_sums, area, nbytes, stats) plus columns, region sums,
    rows_times (a range of rows times node values) and refine; solve() runs link_solve's sweeps.

    The ray hits (hit_row, hit_col, hit_val: patch i's share of rays reaching patch j) are kept
    sorted by row, then tree order; each links to hit_target, the node its oracle chose (_targets),
    and adds into link hit_link. Links are sorted by row (ptr: each row's run)."""

    method = "hierarchical"

    def __init__(self, tree, hit_row, hit_col, hit_val, area, patch_normal, stats=None, fixed=None):
        self.tree = tree
        self.area = np.asarray(area, dtype=np.float64)
        self.normal = patch_normal
        P = tree.n_patches
        order = np.argsort(np.asarray(hit_row, dtype=np.int64) * max(P, 1) + tree.position[hit_col])
        self.hit_row = np.asarray(hit_row, dtype=np.int32)[order]         # sorted by row, then tree order
        self.hit_col = np.asarray(hit_col, dtype=np.int32)[order]
        self.hit_val = np.asarray(hit_val, dtype=np.float32)[order]
        self.fixed = fixed          # (row, col, val) links that never aggregate (exact emitter columns)
        self.stats = dict(stats or {})
        self.min_depth = np.zeros(len(self.hit_row), dtype=np.int8)     # hits link no coarser than this
        self.passes = 0
        self.hit_target = self._targets(np.arange(len(self.hit_row)))
        f = fixed if fixed is not None else (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
        r = np.concatenate([self.hit_row, f[0]]).astype(np.int64)
        c = np.concatenate([self.hit_target, f[1]]).astype(np.int64)
        v = np.concatenate([self.hit_val.astype(np.float64), f[2]])
        self.row, self.col, self.val, inv = _merge(r, c, v, tree.n_nodes)
        self.hit_link = inv[:len(self.hit_row)]
        self._sort_links()

    def __len__(self):
        return len(self.area)

    # ---------------------------------------------------------------- links
    def _targets(self, idx):
        """Node each hit idx (ascending) links to: the coarsest admissible ancestor of its patch, no
        coarser than its min_depth. Hits are in (row, tree) order, so the hits of one row that
        share an ancestor are one run and the oracle runs once per run; rows are independent, so
        chunks of whole rows run in threads."""
        idx = np.asarray(idx)

        def part(a, b):
            k = idx[a:b]
            return _link_targets(self.tree, self.normal, self.hit_row[k], self.hit_col[k], self.min_depth[k])
        parts = threads.chunk_map(part, len(idx), runs=self.hit_row[idx])
        return np.concatenate(parts) if len(parts) > 1 else parts[0]

    def _sort_links(self):
        order = np.argsort(self.row, kind="stable")
        if not np.array_equal(order, np.arange(len(order))):
            self.row, self.col, self.val = self.row[order], self.col[order], self.val[order]
            rank = np.empty_like(order)
            rank[order] = np.arange(len(order))
            self.hit_link = rank[self.hit_link]
        # compact types: 12 bytes per link, 21 per kept ray hit
        self.row, self.col = self.row.astype(np.int32), self.col.astype(np.int32)
        self.val = self.val.astype(np.float32)
        self.hit_link, self.hit_target = self.hit_link.astype(np.int32), self.hit_target.astype(np.int32)
        self.ptr = np.searchsorted(self.row, np.arange(len(self) + 1))
        t = self.tree
        self.stats.update(links=int(len(self.val)), cluster_links=int((self.col >= t.n_patches).sum()),
                          hits=int(len(self.hit_val)), clusters=int(t.n_nodes - t.n_patches),
                          refine_passes=self.passes)

    def refine(self, B, rho):
        """Open cluster links whose error estimate is too large (see the module docstring), level by
        level under the same B until none is: their hits link finer, the other links stay.
        Returns the number of links opened."""
        t = self.tree
        spread = t.spread(B)
        scale_all = np.maximum(B.sum(axis=1), 1e-3 * max(float(B.sum(axis=1).mean()), 1e-300))
        rho_max = rho.max(axis=1)
        opened = 0
        for _ in range(t.depth_count):
            cl = np.flatnonzero(self.col >= t.n_patches)
            i, C = self.row[cl], self.col[cl]
            bad = np.zeros(len(self.val), dtype=bool)
            bad[cl[self.val[cl] * rho_max[i] * spread[C] > REFINE_ERROR * scale_all[i]]] = True
            n_bad = int(bad.sum())
            if n_bad == 0:
                break
            opened += n_bad
            hits = np.flatnonzero(bad[self.hit_link])
            self.min_depth[hits] = t.depth[self.hit_target[hits]] + 1
            self.hit_target[hits] = self._targets(hits)
            r, c, v, inv = _merge(self.hit_row[hits].astype(np.int64), self.hit_target[hits],
                                  self.hit_val[hits].astype(np.float64), t.n_nodes)
            keep = ~bad
            new_index = np.cumsum(keep) - 1
            self.hit_link = new_index[self.hit_link]
            self.hit_link[hits] = int(keep.sum()) + inv
            self.row = np.concatenate([self.row[keep], r])
            self.col = np.concatenate([self.col[keep], c])
            self.val = np.concatenate([self.val[keep], v])
        if opened:
            self.passes += 1
            self._sort_links()
        return opened

    # ---------------------------------------------------------------- the Transport interface
    def matvec(self, B):
        """Irradiance H (P,3) = links @ pull(B), float64."""
        B = np.asarray(B, dtype=np.float64)
        return self.rows_times(self.tree.pull(B), 0, len(self))

    def rows_times(self, X, s, t):
        """(t-s, k) rows s..t-1 of the links times X (n_nodes, k): each row's links are one run
        (ptr), summed per channel (contiguous columns: 3x faster than bincount over X[c, ch]);
        chunks of rows in threads."""
        X = [np.ascontiguousarray(X[:, ch]) for ch in range(X.shape[1])]
        ptr = self.ptr
        # at least MIN_CHUNK links per chunk
        rows_per_chunk = (t - s) * threads.MIN_CHUNK // max(int(ptr[t] - ptr[s]), 1)
        parts = threads.chunk_map(lambda a, b: self._rows_of(X, s + a, s + b), t - s, min_chunk=max(1, rows_per_chunk))
        return np.concatenate(parts) if len(parts) > 1 else parts[0]

    def _rows_of(self, X, s, t):
        """rows_times for X given as its contiguous columns."""
        a, b = self.ptr[s], self.ptr[t]
        out = np.zeros((t - s, len(X)))
        lo = self.ptr[s:t]
        live = self.ptr[s + 1:t + 1] > lo
        if b > a:
            v, c, seg = self.val[a:b], self.col[a:b], lo[live] - a
            for ch, Xc in enumerate(X):
                out[live, ch] = np.add.reduceat(v * Xc[c], seg)
        return out

    def row_sums(self):
        return np.bincount(self.row, weights=self.val, minlength=len(self))

    def columns(self, cols):
        """(P,k) F of every patch to the patches `cols` (their links as leaves)."""
        cols = np.asarray(cols, dtype=np.int64)
        out = np.zeros((len(self), len(cols)))
        pos = np.full(self.tree.n_nodes, -1)
        pos[cols] = np.arange(len(cols))
        m = pos[self.col] >= 0
        np.add.at(out, (self.row[m], pos[self.col[m]]), self.val[m])
        return out

    def region_sums(self, region):
        """(hits, same) (P,): row sums, and the part reaching the row's own region (region: (P,))."""
        region = np.asarray(region)
        same = self.tree.node_labels(region)[self.col] == region[self.row]
        return self.row_sums(), np.bincount(self.row, weights=self.val * same, minlength=len(self))

    def reciprocity_error(self):
        """max over patch pairs of |A_i F_ij - A_j F_ji| / max(A_i F_ij), on the patch-to-patch
        values the links are made of (before they are grouped into clusters)."""
        P = len(self)
        r, c = self.hit_row.astype(np.int64), self.hit_col.astype(np.int64)
        G = self.area[r] * self.hit_val
        if not len(G):
            return 0.0
        key, back = r * P + c, c * P + r                    # unique per (row, column)
        order = np.argsort(key)
        pos = np.clip(np.searchsorted(key[order], back), 0, len(key) - 1)
        found = key[order][pos] == back
        G_back = np.where(found, G[order][pos], 0.0)
        return float(np.abs(G - G_back).max() / max(G.max(), 1e-30))

    @property
    def nbytes(self):
        return int(self.row.nbytes + self.col.nbytes + self.val.nbytes + self.hit_row.nbytes
                   + self.hit_col.nbytes + self.hit_val.nbytes + self.hit_target.nbytes)

    # ---------------------------------------------------------------- solve
    def solve(self, name, rho, e, tol=1e-4, maxiter=None, callback=None, x0=None):
        """B with (I - R links pull) B = e by Jacobi or block Gauss-Seidel (link_solve); between
        converged solves the links are refined (refine, at most REFINE_PASSES rounds) and the solve
        resumes from the last B."""
        if name not in SOLVERS:
            raise InvalidScene(f"solver {name!r} needs the dense transport; the hierarchical one solves with "
                               + " or ".join(SOLVERS))
        if (rho >= 1).any() or (rho < 0).any():
            raise InvalidScene("reflectance must be in [0, 1) for the radiosity system to be solvable")
        mon = Monitor(name, tol, maxiter, callback, float(rho.max()) if rho.size else 0.0)
        B, opened = refined_solve(self, rho, e, mon, maxiter or 5000, x0, _sweep_blocks(name, len(self)),
                                  REFINE_PASSES)
        self.stats["links_opened"] = opened
        return B, mon.finish()


def _sweep_blocks(name, P):
    """Row ranges (s, u) of one sweep over P rows: for gauss_seidel blocks of at most GS_BLOCK rows,
    at least GS_MIN_BLOCKS of them; for jacobi one range."""
    step = max(1, min(GS_BLOCK, -(-P // GS_MIN_BLOCKS)))
    return [(s, min(P, s + step)) for s in range(0, P, step)] if name == "gauss_seidel" else [(0, P)]


def _link_targets(tree, normal, hit_row, hit_col, min_depth):
    """For ray hits of patches hit_row on patches hit_col (in (row, tree) order), the node each links
    to: the coarsest ancestor of hit_col, at depth min_depth or finer, that is admissible for
    hit_row (_admissible), else hit_col itself. normal (P,3): the patches' unit normals."""
    t = tree
    P = t.n_patches
    i = hit_row.astype(np.int64)
    j = hit_col.astype(np.int64)
    md = min_depth
    target = j.copy()
    todo = np.arange(len(i))
    for L in range(t.depth_count - 1):
        if todo.size == 0:
            break
        a = t.anc[L, j[todo]]
        ii, mm = i[todo], md[todo]
        head = np.ones(todo.size, dtype=bool)
        head[1:] = (ii[1:] != ii[:-1]) | (a[1:] != a[:-1]) | (mm[1:] != mm[:-1])
        h = np.flatnonzero(head)
        ok = (a[h] >= P) & (mm[h] <= L)
        if ok.any():
            hk = h[ok]
            ok[ok] = _admissible(t, normal, ii[hk], a[hk])
        pick = ok[np.cumsum(head) - 1]
        target[todo[pick]] = a[pick]
        todo = todo[~pick]
    return target


def _admissible(tree, normal, i, C):
    """(n,) whether patch i may link to node C (the oracle): C lies in front of i and faces it, its
    bounding radius is at most THETA times its gap to i, and its coherence is at least COHERENCE."""
    t = tree
    d = t.centroid[C] - t.centroid[i]
    dist = np.linalg.norm(d, axis=1)
    gap = dist - t.radius[i] - t.radius[C]
    ok = (t.radius[C] <= THETA * gap) & (t.coherence[C] >= COHERENCE)
    ok &= np.einsum("ij,ij->i", t.normal[C], d) < 0          # C faces i
    ok &= np.einsum("ij,ij->i", normal[i], d) > 0             # C lies in front of i
    return ok


def symmetric_hits(r, c, v, area):
    """Leaf entries over the union of the pairs (i, j) and (j, i), made reciprocal as the dense
    path's transport.dense.symmetrize does: G_ij = A_i A_j (F_ij + F_ji) / (A_i + A_j), the
    inverse-variance mean of the two ray estimates; returns (i, j, G_ij / A_i)."""
    P = len(area)
    zeros = np.zeros(len(v))
    key = np.concatenate([r * P + c, c * P + r])
    uk, inv = unique_inverse(key)
    fwd = np.bincount(inv, weights=np.concatenate([v, zeros]), minlength=len(uk))
    back = np.bincount(inv, weights=np.concatenate([zeros, v]), minlength=len(uk))
    i, j = uk // P, uk % P
    return i, j, area[j] * (fwd + back) / (area[i] + area[j])


def balance_links(i, j, val, area, target, iterations=100, tol=1e-5):
    """transport.dense.balance on sparse entries: F_ij <- d_i F_ij d_j (reciprocity kept) until rows with
    a finite target sum to it and no row sums above 1. Returns the scaled values."""
    P = len(area)
    target = np.minimum(target, 1.0)
    fixed = np.isfinite(target)
    d = np.ones(P)
    order = None if (np.diff(i) >= 0).all() else np.argsort(i, kind="stable")
    ii, jj, vv = (i, j, val) if order is None else (i[order], j[order], val[order])
    # each row's entries as one run: row sums by reduceat (2x faster than bincount), chunks of
    # rows in threads
    seg = np.flatnonzero(np.r_[True, ii[1:] != ii[:-1]]) if len(ii) else np.zeros(0, dtype=np.int64)
    rows = ii[seg]
    ends = np.r_[seg[1:], len(ii)]
    min_rows = max(1, len(seg) * threads.MIN_CHUNK // max(len(ii), 1))    # MIN_CHUNK entries

    buf = np.empty(len(vv))           # reused: no new pages each iteration

    def row_sums(d):
        """sum_j vv d[jj] per row."""
        def part(a, b):
            lo, hi = seg[a], ends[b - 1]
            w = buf[lo:hi]
            np.take(d, jj[lo:hi], out=w, mode="clip")      # ("raise" with out= is 3x slower)
            np.multiply(w, vv[lo:hi], out=w)
            return np.add.reduceat(w, seg[a:b] - lo)
        out = np.zeros(P)
        if len(seg):
            out[rows] = np.concatenate(threads.chunk_map(part, len(seg), min_chunk=min_rows))
        return out
    s = row_sums(d)
    for _ in range(iterations):
        want = np.where(fixed, target, np.minimum(s, 1.0))
        live = (s > 0) & (want > 0)             # empty rows cannot be scaled
        if not live.any() or np.abs(s - want)[live].max() < tol:
            break
        d *= np.sqrt(np.where((s > 0) & (want > 0), want / np.maximum(s, 1e-30), 1.0))
        s = d * row_sums(d)
    return val * d[i] * d[j]


def _merge(r, c, v, n_nodes):
    """Links (row, col, val) with duplicates summed, and the link of each input entry."""
    key = r * n_nodes + c
    uk, inv = unique_inverse(key)
    return uk // n_nodes, uk % n_nodes, np.bincount(inv, weights=v, minlength=len(uk)), inv


def link_transport(scene, elements, layout, info, area, exact_args):
    """LinkTransport of the clustered rays' hits: exact links to small emitters replace the rays' hits
    on them (their own rows stay ray-sampled); the other hits are made reciprocal and balanced as on
    the dense path (symmetric_hits, balance_links); rows of patches none of whose rays escaped are
    then scaled to sum exactly 1. info: clustered_form_factors(sparse=True)'s; area: (P,) visible
    patch areas (m^2); exact_args: light.selection.exact_columns' arguments."""
    P = len(layout)
    r, c, v = info.pop("hits")
    raw_rows = np.bincount(r, weights=v, minlength=P)
    fixed, em = _exact_links(exact_args, info, area, raw_rows, P)
    r, c, v = _open_hits(r, c, v, info["valid"], em)
    fixed_sum = np.bincount(fixed[0], weights=fixed[2], minlength=P)
    r, c, v = _reciprocal_hits(r, c, v, em, info, area, raw_rows, fixed_sum)
    v, fixed = _close_rows(r, v, fixed, fixed_sum, info["escaped"], P)
    tree = PatchTree(layout, regions(scene)[layout.face], *layout.bounds(elements), area=area)
    stats = {"rays_per_patch": info["rays_per_patch"], "closed_patches": int(info["closed"].sum()),
             "valid_share_min": float(info["valid"].min()) if P else 1.0,
             "lost_max": float(info["lost"].max()) if P else 0.0}
    out = LinkTransport(tree, r, c, v, area, layout.normal, stats, fixed=tuple(fixed))
    rows = out.row_sums()
    out.stats.update(row_sum_max=float(rows.max()) if P else 0.0, row_sum_min=float(rows.min()) if P else 0.0)
    return out


def _exact_links(exact_args, info, area, raw_rows, P):
    """The exact links to small emitters ([rows, columns, F], from light.selection.exact_columns) and
    the (P,) mask of the emitters' patches (None: no small emitter). raw_rows (P,): the rays' row
    sums."""
    fixed = [np.zeros(0, dtype=np.int64)] * 2 + [np.zeros(0)]
    em_cols = []
    for cols, exact, _ in exact_columns(*exact_args):
        em_cols.append(cols)
        exact = exact * (info["valid"] > 0)[:, None]
        # reciprocity: all the receivers together take A_j times the share of the emitter's own rays
        # that reach something (1 in a closed room), as the dense path's balance makes them; the exact
        # columns keep their shape (their quadrature at receivers beside the emitter loses ~0.5%).
        # Only a small correction: an emitter whose light goes mostly into contacts or hidden patches
        # keeps its columns
        got = (area[:, None] * exact).sum(axis=0)
        want = area[cols] * np.where(info["closed"][cols], 1.0, raw_rows[cols])
        exact = exact * np.where(got > 0, np.clip(want / np.where(got > 0, got, 1.0), 0.95, 1.05), 1.0)[None]
        ii, kk = np.nonzero((exact > 0) & (info["valid"][cols] > 0)[None])
        fixed = [np.concatenate([fixed[0], ii]), np.concatenate([fixed[1], cols[kk]]),
                 np.concatenate([fixed[2], exact[ii, kk]])]
    if not em_cols:
        return fixed, None
    em = np.zeros(P, dtype=bool)
    em[np.concatenate(em_cols)] = True
    return fixed, em


def _open_hits(r, c, v, valid, em):
    """The hits (r, c, v) on patches open to the scene (valid > 0) that are not small emitters (em)."""
    # hits on patches with nothing open to the scene (their sample points all touch another face or
    # lie inside an object) stand for light that reaches the faces around them: left out, and the
    # closed rows renormalised below (on the dense path symmetrize() gives them a zero weight)
    keep = valid[c] > 0
    if em is not None:               # the exact columns replace the rays' hits on small emitters
        keep &= ~em[c]
    return r[keep], c[keep], v[keep]


def _reciprocal_hits(r, c, v, em, info, area, raw_rows, fixed_sum):
    """Reciprocity and row balance as on the dense path (symmetric_hits, balance_links to
    transport.dense.row_targets less the exact links' sums fixed_sum), over the pairs rays found
    either way; the rows of small emitters (em) keep their own rays (their columns are exact)."""
    if em is not None:
        own = em[r]
        er, ec, ev = r[own], c[own], v[own]
        r, c, v = r[~own], c[~own], v[~own]
    r, c, v = symmetric_hits(r, c, v, area)
    n = info["rays_per_patch"] * np.maximum(info["valid"], 1e-9)
    target = row_targets(raw_rows, n, info["escaped"] == 0) - fixed_sum
    if em is not None:
        target[em] = np.nan
    v = balance_links(r, c, v, area, np.maximum(target, 0.0))
    if em is not None:
        r, c, v = np.concatenate([r, er]), np.concatenate([c, ec]), np.concatenate([v, ev])
    return r, c, v


def _close_rows(r, v, fixed, fixed_sum, escaped, P):
    """(v, fixed) with closed rows (no ray escaped: escaped (P,) == 0) scaled to sum 1 with their
    exact links (fixed_sum), and the exact links scaled so that no row sums above 1."""
    hit_sum = np.bincount(r, weights=v, minlength=P)
    scale = np.ones(P)
    # no ray escaped: the patch's rays that reached a back face started inside another object (a
    # point beside an intersection); the row is closed, its hits stand for all of its light
    closed = (escaped == 0) & (hit_sum > 0)
    scale[closed] = np.maximum(1.0 - fixed_sum[closed], 0.0) / hit_sum[closed]
    v = v * scale[r]
    # exact columns alone: no row above 1, and a closed row that only they fill sums to 1
    only = (escaped == 0) & (hit_sum == 0) & (fixed_sum > 0)
    norm = np.where(only, fixed_sum, np.maximum(fixed_sum, 1.0))
    fixed[2] = fixed[2] / np.where(norm > 0, norm, 1.0)[fixed[0]]
    return v, fixed


def link_memory(n_patches, rays_per_patch):
    """Peak bytes of the hierarchical transport for n_patches (plus 200 MB for everything else)."""
    return int(LINK_BYTES * n_patches * rays_per_patch * 0.5 + 200e6)
