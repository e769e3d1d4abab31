"""How messages name and count things: one place for the articles and plurals."""

from __future__ import annotations


def article(word: str) -> str:
    """`word` with its indefinite article: 'an evaluation', 'a sweep', "an 'exploration'"."""
    first = word.lstrip("'\"")[:1].lower()  # a quoted name goes by its first letter
    return f"{'an' if first and first in 'aeiou' else 'a'} {word}"


def count(n: int, noun: str) -> str:
    """`n` and the noun, plural unless n is 1: '1 decision', '3 decisions'."""
    return f"{n} {noun}{'' if n == 1 else 's'}"
