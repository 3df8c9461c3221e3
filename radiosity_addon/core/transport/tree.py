"""PatchTree: a binary cluster tree over the patches of each connected region, ordered by orientation
class and a Morton curve of the centroids; the nodes that the hierarchical transport links to."""
import numpy as np


class PatchTree:
    """Cluster tree over patches; node ids 0..P-1 are the patches, P..P+N-1 the clusters.

    anc[L, j]: node of patch j at depth L (0: its region's root; the patch itself once its run has
    one patch). Node arrays (P+N,): area, centroid, radius, normal (area-weighted mean, not unit),
    coherence, region, depth."""

    def __init__(self, patches, region, lo, hi, area=None):
        """area: (P,) m^2 each patch weighs with in its clusters (default patches.area): the visible
        area, so that parts buried inside objects, which no ray reaches, do not dilute a cluster."""
        P = len(patches)
        self.n_patches = P
        region = np.asarray(region, dtype=np.int64)
        order = _tree_order(patches.centroid, patches.normal, region)
        self.position = np.empty(P, dtype=np.int64)           # of each patch in the tree order
        self.position[order] = np.arange(P)
        self.anc, self.n_nodes = _ancestors(region, order)
        A = np.asarray(patches.area if area is None else area, dtype=np.float64)
        self._node_sums(A, patches.centroid, patches.normal, lo, hi)
        self.region = self.node_labels(region)

    def _node_sums(self, A, c, n, lo, hi):
        """Every node's area, depth, area-weighted centroid and normal, coherence and bounding radius
        (from the patches' areas A (P,), centroids, normals and bounding boxes lo, hi (P,3))."""
        anc, N, P = self.anc, self.n_nodes, self.n_patches
        D = anc.shape[0]
        self.area = np.zeros(N)
        wc = np.zeros((N, 3))
        wn = np.zeros((N, 3))
        self.depth = np.zeros(N, dtype=np.int64)
        nlo = np.full((N, 3), np.inf)
        nhi = np.full((N, 3), -np.inf)
        self.area[:P] = A
        wc[:P] = A[:, None] * c
        wn[:P] = A[:, None] * n
        nlo[:P], nhi[:P] = lo, hi
        for L in range(D):
            a = anc[L]
            inner = a >= P
            ai = a[inner]
            self.depth[ai] = L
            self.area += np.bincount(ai, weights=A[inner], minlength=N)
            for d in range(3):
                wc[:, d] += np.bincount(ai, weights=A[inner] * c[inner, d], minlength=N)
                wn[:, d] += np.bincount(ai, weights=A[inner] * n[inner, d], minlength=N)
            np.minimum.at(nlo, ai, lo[inner])
            np.maximum.at(nhi, ai, hi[inner])
        self.depth[:P] = D
        self.centroid = wc / np.maximum(self.area, 1e-300)[:, None]
        self.normal = wn / np.maximum(self.area, 1e-300)[:, None]
        self.coherence = np.linalg.norm(self.normal, axis=1)
        self.radius = 0.5 * np.linalg.norm(nhi - nlo, axis=1)

    def node_labels(self, labels):
        """(P+N,) a per-patch label (P,) given to every node; a cluster's patches share one (regions)."""
        out = np.zeros(self.n_nodes, dtype=np.asarray(labels).dtype)
        out[:self.n_patches] = labels
        for L in range(self.anc.shape[0]):
            out[self.anc[L]] = labels
        return out

    @property
    def depth_count(self):
        return self.anc.shape[0]

    def pull(self, B):
        """(P+N,C): B at the patches, the area-weighted mean of B over each cluster."""
        P, N = self.n_patches, self.n_nodes
        X = np.zeros((N, B.shape[1]))
        X[:P] = B
        A = self.area[:P]
        for L in range(self.depth_count):
            a = self.anc[L]
            inner = a >= P
            for ch in range(B.shape[1]):
                X[:, ch] += np.bincount(a[inner], weights=A[inner] * B[inner, ch], minlength=N)
        X[P:] /= np.maximum(self.area[P:], 1e-300)[:, None]
        return X

    def spread(self, B):
        """(N_all,) sum over channels of the area-weighted standard deviation of B over each node."""
        X = self.pull(B)
        X2 = self.pull(B * B)
        return np.sqrt(np.maximum(X2 - X * X, 0.0)).sum(axis=1)


def _morton(q):
    """Interleaved bits of three 10-bit integer coordinates (n,3) -> (n,) int64."""
    out = np.zeros(len(q), dtype=np.int64)
    for bit in range(10):
        for d in range(3):
            out |= ((q[:, d] >> bit) & 1) << (3 * bit + d)
    return out


def _tree_order(c, n, region):
    """The patches' order in the tree (P,): by region, orientation class (the normal's dominant axis
    and its sign), then a Morton curve of the centroids c (P,3) within the region's bounding box."""
    P = len(c)
    axis = np.abs(n).argmax(axis=1)
    orient = 2 * axis + (n[np.arange(P), axis] < 0)
    rlo = np.full((region.max() + 1 if P else 0, 3), np.inf)
    rhi = np.full_like(rlo, -np.inf)
    np.minimum.at(rlo, region, c)
    np.maximum.at(rhi, region, c)
    q = (c - rlo[region]) / np.maximum(rhi[region] - rlo[region], 1e-12)
    return np.lexsort((_morton(np.clip((q * 1023).astype(np.int64), 0, 1023)), orient, region))


def _ancestors(region, order):
    """anc (D,P): the node of each patch at each depth, each region's run of the tree order halved
    per level (a run of one patch is the patch itself), and the number of nodes P + N."""
    P = len(order)
    rs = region[order]
    size = np.bincount(rs)
    start = np.concatenate([[0], np.cumsum(size)])[:-1]
    pos = np.arange(P) - start[rs]
    cnt = size[rs]
    leaf_depth = np.ceil(np.log2(np.maximum(cnt, 1))).astype(np.int64)
    D = int(leaf_depth.max()) + 1 if P else 1
    anc = np.empty((D, P), dtype=np.int64)
    next_id = P
    for L in range(D):
        k = (pos << L) // cnt
        key = rs * (1 << D) + k
        uniq, inv, members = np.unique(key, return_inverse=True, return_counts=True)
        inv = inv.ravel()
        single = members == 1
        ids = np.empty(len(uniq), dtype=np.int64)
        n_new = int((~single).sum())
        ids[~single] = next_id + np.arange(n_new)
        ids[single] = -1
        next_id += n_new
        node = ids[inv]
        node = np.where(node < 0, order, node)
        anc[L, order] = node
    return anc, next_id
