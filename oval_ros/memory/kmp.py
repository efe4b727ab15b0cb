"""Knuth–Morris–Pratt substring search, as the paper's query uses (§III-D)."""

from __future__ import annotations

from collections.abc import Iterator


def prefix_function(pattern: str) -> list[int]:
    """π[i] = length of the longest proper prefix of pattern[:i+1] that is also its suffix."""
    pi = [0] * len(pattern)
    k = 0
    for i in range(1, len(pattern)):
        while k > 0 and pattern[i] != pattern[k]:
            k = pi[k - 1]
        if pattern[i] == pattern[k]:
            k += 1
        pi[i] = k
    return pi


def kmp_find_all(text: str, pattern: str, pi: list[int] | None = None) -> Iterator[int]:
    """Start indices of every (overlapping) occurrence of a non-empty pattern in text."""
    if not pattern:
        raise ValueError("empty pattern")
    if pi is None:
        pi = prefix_function(pattern)
    m = len(pattern)
    k = 0
    for i, ch in enumerate(text):
        while k > 0 and ch != pattern[k]:
            k = pi[k - 1]
        if ch == pattern[k]:
            k += 1
        if k == m:
            yield i - m + 1
            k = pi[k - 1]


def kmp_contains(text: str, pattern: str) -> bool:
    """Whether pattern occurs in text (the same answer as ``pattern in text``)."""
    return pattern == "" or next(kmp_find_all(text, pattern), None) is not None


def names_head(text: str, pattern: str, pi: list[int] | None = None) -> bool:
    """Whether ``pattern`` is the head of the label ``text``: a KMP occurrence on word
    boundaries that ends the label (English compounds put the head noun last).

    "desk" names "green desk" and "flat screen tv" names a tv, but "desk lamp" is a lamp,
    "tv remote" a remote and "tv stand" a stand; "cupboard" does not hold "cup". The
    paper matches any substring; requiring the head keeps its "desk" -> "green desk"
    example and stops a goal from matching the objects it only qualifies.
    """
    n, m = len(text), len(pattern)
    if n < m:
        return False
    start = n - m
    for found in kmp_find_all(text, pattern, pi):
        if found == start and (start == 0 or text[start - 1] == " "):
            return True
    return False
