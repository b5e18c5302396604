"""A binary min-heap over two parallel arrays (priority f, integer id), for numba search loops.

Shared by the kinodynamic search and the Fan et al. grid A*: both keep `hf` (float64) and `hid`
(int64) arrays and a size, and use lazy deletion (stale entries are skipped when popped), which
numba compiles to tight loops that heapq over Python tuples cannot match.
"""

import numba


@numba.njit(cache=True)
def heap_push(hf, hid, size, f, nid):
    """Push (f, nid) onto the heap held in hf[:size], hid[:size] (capacity checked by the caller); new size."""
    i = size
    hf[i] = f
    hid[i] = nid
    while i > 0:
        par = (i - 1) >> 1
        if hf[par] <= hf[i]:
            break
        hf[par], hf[i] = hf[i], hf[par]
        hid[par], hid[i] = hid[i], hid[par]
        i = par
    return size + 1


@numba.njit(cache=True)
def heap_pop(hf, hid, size):
    """Pop the entry with the smallest f: (nid, new size)."""
    nid = hid[0]
    size -= 1
    hf[0] = hf[size]
    hid[0] = hid[size]
    i = 0
    while True:
        lft = 2 * i + 1
        if lft >= size:
            break
        m = lft
        if lft + 1 < size and hf[lft + 1] < hf[lft]:
            m = lft + 1
        if hf[i] <= hf[m]:
            break
        hf[m], hf[i] = hf[i], hf[m]
        hid[m], hid[i] = hid[i], hid[m]
        i = m
    return nid, size
