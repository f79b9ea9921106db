"""The slip test's "recorded == published" line, as a check over the project's own topics.

The nodes count what they publish (stats files, /cmd_vel by the launcher); the bag on disk says
what was recorded, per topic and type. Only topics the project publishes are compared, and on
each only the type the project publishes there, so anything other participants of the domain
publish (other types, other topics) neither hides a loss nor counts as one. Messages of another
publisher with the project's type on a project topic cannot be told apart in the bag: they show
up as `extra`, and the line then says the count is not exact instead of claiming equality.
"""

from __future__ import annotations


def check(
    published: dict[str, int],
    type_counts: dict[str, dict[str, int]] | None,
    own_types: dict[str, str],
    foreign_publishers: dict[str, list[str]],
    bag_error: str | None = None,
) -> dict[str, object]:
    """`ok`: every published message is in the bag; `exact`: and nothing else is there."""
    if bag_error is not None or type_counts is None:
        return {"ok": False, "exact": False, "error": bag_error or "no bag"}
    recorded, missing, extra = {}, {}, {}
    for topic, n in sorted(published.items()):
        by_type = type_counts.get(topic, {})
        own = own_types.get(topic)
        got = by_type.get(own, 0) if own else sum(by_type.values())
        recorded[topic] = got
        if got < n:
            missing[topic] = n - got
        elif got > n:
            extra[topic] = got - n
    foreign = {t: p for t, p in foreign_publishers.items() if t in published and p}
    ok = not missing and bool(published)
    return {
        "ok": ok,
        "exact": ok and not extra and not foreign,
        "published": dict(sorted(published.items())),
        "recorded": recorded,
        "missing": missing,
        "extra": extra,
        "foreign_publishers": foreign,
    }


def line(result: dict[str, object]) -> str:
    """One honest line: True only if the counts match exactly on every project topic."""
    if "error" in result:
        return f"recorded == published: False (cannot check: {result['error']})"
    if not result["ok"]:
        return f"recorded == published: False, missing {result['missing'] or 'everything'}"
    if not result["exact"]:
        return (
            "recorded == published: not exact (nothing missing; other publishers on the "
            f"project's topics: extra {result['extra']}, {result['foreign_publishers']})"
        )
    return "recorded == published: True"
