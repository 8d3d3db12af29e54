"""Memoised reads during one pass over a document in which nothing is edited.

Nets and routes read every pin and every trace of a sheet, often many times in one pass (each net
of a setup asks for the same copper analysis; each trace end looks its pin up). Inside
``with reading(doc):`` such reads are computed once per key and reused; outside, every call
computes afresh. The caller promises that the document does not change inside the block (only
results are read; results written by the block's own objects are not read back).
"""

from contextlib import contextmanager

_ACTIVE = {}          # document name -> [depth, {key: value}]


@contextmanager
def reading(doc):
    """Reads of ``doc`` through memo() are memoised until the outermost block ends."""
    entry = _ACTIVE.setdefault(doc.Name, [0, {}])
    entry[0] += 1
    try:
        yield
    finally:
        entry[0] -= 1
        if entry[0] == 0:
            _ACTIVE.pop(doc.Name, None)


def memo(doc, key, compute):
    """compute() once per ``key`` inside a reading(doc) block, every time outside one."""
    entry = _ACTIVE.get(doc.Name)
    if entry is None:
        return compute()
    cache = entry[1]
    if key not in cache:
        cache[key] = compute()
    return cache[key]
