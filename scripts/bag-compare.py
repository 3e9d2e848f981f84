#!/usr/bin/env python3
"""Message-for-message comparison of two bags (the restructuring's bag-identity check).

    scripts/bag-compare.py BAG_A BAG_B [--ignore TOPIC ...]

BAG_* is a bag folder (or one .mcap). Per topic, the sequence of serialized payloads (CDR bytes, in
log order) must be identical; topics whose content depends on the wall clock are ignored by default
(/diagnostics: lockstep speed; /rosout: log text with wall stamps; /parameter_events). Exit 0 = identical.
Uses the Python `mcap` reader, independent of Tendon's own bag crate.
"""
import argparse, hashlib, pathlib, sys
from mcap.reader import make_reader

DEFAULT_IGNORE = ["/diagnostics", "/rosout", "/parameter_events", "/tendon/ready"]


def load(path):
    p = pathlib.Path(path)
    files = sorted(p.glob("*.mcap")) if p.is_dir() else [p]
    if not files:
        sys.exit(f"{path}: no .mcap files")
    topics = {}
    for f in files:
        with open(f, "rb") as fh:
            for schema, channel, msg in make_reader(fh).iter_messages(log_time_order=True):
                t = topics.setdefault(channel.topic, {"type": schema.name if schema else "", "data": []})
                t["data"].append(bytes(msg.data))
    return topics


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("a"); ap.add_argument("b")
    ap.add_argument("--ignore", action="append", default=[])
    a = ap.parse_args()
    ignore = set(DEFAULT_IGNORE + a.ignore)
    A, B = load(a.a), load(a.b)
    bad = 0
    for topic in sorted(set(A) | set(B)):
        if topic in ignore:
            continue
        ta, tb = A.get(topic), B.get(topic)
        if ta is None or tb is None:
            print(f"DIFF {topic}: only in {'A' if tb is None else 'B'}"); bad += 1; continue
        if ta["type"] != tb["type"]:
            print(f"DIFF {topic}: type {ta['type']} vs {tb['type']}"); bad += 1; continue
        da, db = ta["data"], tb["data"]
        if da != db:
            first = next((i for i, (x, y) in enumerate(zip(da, db)) if x != y), min(len(da), len(db)))
            print(f"DIFF {topic}: {len(da)} vs {len(db)} messages, first difference at #{first}"); bad += 1
        else:
            h = hashlib.sha256(b"".join(da)).hexdigest()[:12]
            print(f"same {topic}: {len(da)} messages ({h})")
    print("IDENTICAL" if bad == 0 else f"{bad} topic(s) differ")
    sys.exit(0 if bad == 0 else 1)


main()
