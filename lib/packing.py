"""Initial plane packings (numpy only): clumps placed at random, fine disks on a lattice.

Used for the asphalt specimen and for the layers of the ballast bed. The coarse
particles are placed by random sequential addition (largest first, random
position and in-plane orientation, no overlap); the gaps are then filled with a
triangular lattice of fine disks whose radii and positions are jittered, keeping
only the sites that overlap nothing. A grid of cells makes the overlap tests
local, so building stays fast for tens of thousands of disks.
"""
import numpy as np

from lib import shapes


class _DiskGrid:
    """Uniform cell grid over disks, for 'does this disk overlap any stored disk' queries."""

    def __init__(self, lower, upper, cell):
        self.lower = np.asarray(lower, float)
        self.cell = float(cell)
        self.shape = np.maximum(1, np.ceil((np.asarray(upper) - self.lower) / self.cell).astype(int) + 1)
        self.cells = {}
        self.rmax = 0.0

    def _index(self, x, y):
        return (int((x - self.lower[0]) // self.cell), int((y - self.lower[1]) // self.cell))

    def add(self, disks):
        for x, y, r in disks:
            self.cells.setdefault(self._index(x, y), []).append((x, y, r))
            self.rmax = max(self.rmax, r)

    def clearance(self, x, y, reach_m):
        """Smallest surface distance from point (x, y) to a stored disk within ``reach_m`` (inf if none)."""
        reach = int(np.ceil((reach_m + self.rmax) / self.cell))
        i0, j0 = self._index(x, y)
        best = np.inf
        for i in range(i0 - reach, i0 + reach + 1):
            for j in range(j0 - reach, j0 + reach + 1):
                for (xo, yo, ro) in self.cells.get((i, j), ()):
                    best = min(best, np.hypot(x - xo, y - yo) - ro)
        return best

    def overlaps(self, x, y, r, clearance=0.0):
        reach = int(np.ceil((r + self.rmax + clearance) / self.cell))
        i0, j0 = self._index(x, y)
        for i in range(i0 - reach, i0 + reach + 1):
            for j in range(j0 - reach, j0 + reach + 1):
                for (xo, yo, ro) in self.cells.get((i, j), ()):
                    if (x - xo) ** 2 + (y - yo) ** 2 < (r + ro + clearance) ** 2:
                        return True
        return False


def place_clumps(lower, upper, sizes, templates, rng, attempts=400, clearance=0.0, obstacles=()):
    """Random sequential addition of clumps of the given sizes (largest first).

    Parameters
    ----------
    lower, upper : (float, float)
        Corners of the region (m) that the clumps' disks must lie in.
    sizes : sequence of float
        Sieve sizes (m), best sorted largest first.
    templates : list of ndarray
        Normalised outlines (see :mod:`lib.shapes`); one is picked at random per clump.
    attempts : int
        Tries per clump before it is given up (the region is then too full).
    clearance : float
        Minimum gap (m) between disks of different clumps.
    obstacles : iterable of ndarray
        Disk arrays (x, y, r) already in place (e.g. sleepers) that clumps may not overlap.

    Returns
    -------
    placed : list of ndarray
        Disks (x, y, r) of each placed clump, in metres.
    template_index : list of int
    missed : int
        Clumps that found no room.
    """
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    grid = _DiskGrid(lower, upper, cell=max(min(sizes) * 0.5, 1e-6) if len(sizes) else 1.0)
    for disks in obstacles:
        grid.add(disks)
    placed, which, missed = [], [], 0
    for size in sizes:
        for _ in range(attempts):
            k = int(rng.integers(len(templates)))
            angle = rng.uniform(0, 2 * np.pi)
            centre = rng.uniform(lower, upper)
            disks = shapes.place(templates[k], size, angle, centre)
            if np.any(disks[:, :2] - disks[:, 2:3] < lower) or np.any(disks[:, :2] + disks[:, 2:3] > upper):
                continue
            if any(grid.overlaps(x, y, r, clearance) for x, y, r in disks):
                continue
            grid.add(disks)
            placed.append(disks)
            which.append(k)
            break
        else:
            missed += 1
    return placed, which, missed


def lattice_fill(lower, upper, radius, rng, obstacles=(), radius_spread=0.15, position_jitter=0.05,
                 min_radius_fraction=0.5):
    """Fine disks on a jittered triangular lattice, avoiding obstacle disks.

    A site next to an obstacle gets a smaller disk that just fits (down to
    ``min_radius_fraction * radius``), so the mortar reaches the stone surfaces
    instead of leaving a lattice-sized gap around every stone.

    Parameters
    ----------
    lower, upper : (float, float)
        Region corners (m); disks lie fully inside.
    radius : float
        Largest fine radius (m); the lattice spacing is 2 * radius.
    obstacles : iterable of ndarray
        Disk arrays (x, y, r) already in place (e.g. clumps); fine disks may not overlap them.
    radius_spread : float
        Radii are drawn uniformly in [radius * (1 - spread), radius].
    position_jitter : float
        Random shift of each site, as a fraction of the radius (kept overlap-free).

    Returns
    -------
    ndarray of shape (n, 3)
        Fine disks (x, y, r) in metres.
    """
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    obstacle_grid = _DiskGrid(lower, upper, cell=4 * radius)
    for disks in obstacles:
        obstacle_grid.add(disks)
    dy = np.sqrt(3.0) * radius
    rows = int(np.floor((upper[1] - lower[1] - 2 * radius) / dy)) + 1
    out = []
    for j in range(rows):
        y = lower[1] + radius + j * dy
        x0 = lower[0] + radius + (radius if j % 2 else 0.0)
        for x in np.arange(x0, upper[0] - radius + 1e-12, 2 * radius):
            r = radius * (1 - radius_spread * rng.uniform())
            # Jitter within the slack this disk has (spacing 2*radius, own radius r <= radius).
            slack = min(radius - r, position_jitter * radius)
            px, py = x + rng.uniform(-slack, slack), y + rng.uniform(-slack, slack)
            if px - r < lower[0] or px + r > upper[0] or py - r < lower[1] or py + r > upper[1]:
                continue
            room = obstacle_grid.clearance(px, py, 2 * radius)
            if room < r:
                r, px, py = room, x, y  # shrink to fit, back on the lattice site
                if r < min_radius_fraction * radius or obstacle_grid.overlaps(px, py, r):
                    continue
            out.append((px, py, r))
    return np.array(out).reshape(-1, 3)


def solid_area(disk_sets):
    """Area (m^2) of a list of clumps (union of each clump's disks, no overlap between clumps)."""
    return float(sum(shapes.union_area(d) for d in disk_sets))


def polygon_fill(polygon, radius):
    """Disks of one radius on a triangular lattice, each fully inside a convex polygon.

    Parameters
    ----------
    polygon : (n, 2) array
        Vertices (m) of a convex polygon, counter-clockwise.
    radius : float
        Disk radius (m); the lattice spacing is 2 * radius.

    Returns
    -------
    ndarray of shape (n, 3)
    """
    poly = np.asarray(polygon, float)
    edges = np.roll(poly, -1, axis=0) - poly
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)  # outward for a counter-clockwise polygon
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    lo, hi = poly.min(axis=0), poly.max(axis=0)
    out = []
    dy = np.sqrt(3.0) * radius
    for j, y in enumerate(np.arange(lo[1] + radius, hi[1], dy)):
        for x in np.arange(lo[0] + radius + (radius if j % 2 else 0.0), hi[0], 2 * radius):
            # signed distance to each edge line, negative inside
            dist = np.einsum("ij,ij->i", np.array([x, y]) - poly, normals)
            if np.all(dist <= -radius):
                out.append((x, y, radius))
    return np.array(out).reshape(-1, 3)



def overlaps_polygon(disks, polygon, clearance=0.0):
    """Which disks reach into a convex polygon (or come within ``clearance`` of it).

    Conservative near the corners (it tests the distance to each edge's line),
    which is what excavating a pocket needs: no kept disk may overlap.

    Returns
    -------
    ndarray of bool, one per disk
    """
    disks = np.asarray(disks, float).reshape(-1, 3)
    poly = np.asarray(polygon, float)
    edges = np.roll(poly, -1, axis=0) - poly
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    # signed distance of each centre to each edge line (n_disks, n_edges), positive outside
    dist = np.einsum("dij,ij->di", disks[:, None, :2] - poly[None, :, :], normals)
    return dist.max(axis=1) < disks[:, 2] + clearance


def drop_clumps(x_range, floor_y, sizes, templates, rng, tries=6, pile=None, max_top=None):
    """Deposit clumps by dropping them one at a time onto the pile (numpy only).

    Each clump (random template, random in-plane orientation) is dropped
    vertically at ``tries`` random positions along the track and kept where it
    comes to rest lowest: at first touch with the pile or the floor (no
    rolling). This builds a pile near 65-70 % solid in 2D, denser than random
    sequential addition (~50 %), so that much less has to compact under gravity.
    Sizes are dropped in random order, so the pile is not sorted by size.

    Parameters
    ----------
    x_range : (float, float)
        Walls (m) the clumps must stay between.
    floor_y : float
        Height (m) of the surface dropped onto.
    sizes : sequence of float
        Sieve sizes (m) of the clumps.
    templates : list of ndarray
        Normalised outlines (see :mod:`lib.shapes`).
    rng : numpy.random.Generator
    tries : int
        Drop positions tried per clump (the lowest landing wins).
    pile : ndarray (n, 3), optional
        Disks already in place (m) to drop onto (e.g. a settled bed and its sleepers).
    max_top : float, optional
        A clump whose top would come to rest above this height (m) is not placed:
        fills hollows up to a level.

    Returns
    -------
    list of ndarray
        Disks (x, y, r) of each clump, in metres.
    """
    x_lo, x_hi = map(float, x_range)
    base = np.empty((0, 3)) if pile is None else np.asarray(pile, float).reshape(-1, 3)
    px, py, pr = base[:, 0].copy(), base[:, 1].copy(), base[:, 2].copy()
    placed = []
    for size in rng.permutation(np.asarray(sizes, float)):
        shape = shapes.place(templates[int(rng.integers(len(templates)))], size, rng.uniform(0, 2 * np.pi), (0.0, 0.0))
        dx, dy, r = shape[:, 0], shape[:, 1], shape[:, 2]
        x_min, x_max = np.max(x_lo + r - dx), np.min(x_hi - r - dx)
        if x_min > x_max:
            continue  # wider than the box
        best = None
        for x0 in rng.uniform(x_min, x_max, tries):
            # resting height of the clump's origin: the highest first touch of any member
            rest = np.max(floor_y + r - dy)
            near = np.abs(px[:, None] - (x0 + dx)[None, :]) < (pr[:, None] + r[None, :])
            if near.any():
                j, i = np.nonzero(near)
                gap = (pr[j] + r[i]) ** 2 - (px[j] - (x0 + dx[i])) ** 2
                rest = max(rest, float(np.max(py[j] + np.sqrt(gap) - dy[i])))
            if best is None or rest < best[1]:
                best = (x0, rest)
        disks = np.column_stack([best[0] + dx, best[1] + dy, r])
        if max_top is not None and np.max(disks[:, 1] + r) > max_top:
            continue
        placed.append(disks)
        px, py, pr = np.concatenate([px, disks[:, 0]]), np.concatenate([py, disks[:, 1]]), np.concatenate([pr, disks[:, 2]])
    return placed
