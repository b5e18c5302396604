import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from agrnav.planning.minheap import heap_pop, heap_push


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=1, max_size=60))
def test_pops_come_out_in_priority_order(values):
    hf = np.empty(len(values))
    hid = np.empty(len(values), dtype=np.int64)
    size = 0
    for i, v in enumerate(values):
        size = heap_push(hf, hid, size, v, i)
    popped = []
    while size > 0:
        nid, size = heap_pop(hf, hid, size)
        popped.append(nid)
    assert sorted(popped) == list(range(len(values)))  # every id exactly once
    assert [values[i] for i in popped] == sorted(values)
