"""``app.api.download_cache.DownloadCache``: bounded in all and per answer, least recently used first out."""

from __future__ import annotations

from app.api.download_cache import DownloadCache


def test_the_least_recently_used_answers_go_first_and_the_total_stays_bounded():
    cache = DownloadCache(max_bytes=100, max_item_bytes=60)
    cache.put(("a", "csv", 0, None), b"x" * 40)
    cache.put(("b", "csv", 0, None), b"y" * 40)
    assert cache.get(("a", "csv", 0, None)) == b"x" * 40  # a is now the most recently used
    cache.put(("c", "csv", 0, None), b"z" * 40)  # 120 bytes: b goes
    assert cache.get(("b", "csv", 0, None)) is None
    assert cache.get(("a", "csv", 0, None)) and cache.get(("c", "csv", 0, None))
    assert cache._bytes == 80


def test_an_answer_over_the_item_limit_is_streamed_whole_and_never_kept():
    cache = DownloadCache(max_bytes=100, max_item_bytes=10)
    assert b"".join(cache.kept(iter(["12345", "67890", "x"]), ("a", "csv", 0, None))) == b"1234567890x"
    assert cache.get(("a", "csv", 0, None)) is None
    assert b"".join(cache.kept(iter(["12345", "é"]), ("b", "csv", 0, None))) == "12345é".encode()
    assert cache.get(("b", "csv", 0, None)) == "12345é".encode()


def test_forget_drops_every_answer_of_the_job():
    cache = DownloadCache()
    for fmt in ("csv", "json"):
        cache.put(("a", fmt, 0, None), b"1")
    cache.put(("b", "csv", 0, None), b"2")
    cache.forget("a")
    assert list(cache._items) == [("b", "csv", 0, None)] and cache._bytes == 1
