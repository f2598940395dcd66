"""Exit 0 when two eval folders hold the same results.jsonl and summary.json, apart from
the figures that measure the host, not the run ("stage_worst_us": compute time on
CLOCK_MONOTONIC, "deadline_misses": stage runs over budget on it, "render_ms_mean" and
"render_ms_max": the LLM Brain's views rendered and encoded; as
tests/support/host_timing.hpp). Everything else must be equal, field for field, in the
same order. Usage: same_results.py DIR_A DIR_B"""
import json
import sys

HOST_TIMING = ("stage_worst_us", "deadline_misses", "render_ms_mean", "render_ms_max")


def without_host_timing(value):
    if isinstance(value, dict):
        return {k: without_host_timing(v) for k, v in value.items() if k not in HOST_TIMING}
    if isinstance(value, list):
        return [without_host_timing(v) for v in value]
    return value


def documents(path):
    with open(path) as f:
        text = f.read()
    if path.endswith(".jsonl"):
        return [json.dumps(without_host_timing(json.loads(line))) for line in text.splitlines() if line]
    return [json.dumps(without_host_timing(json.loads(text)))]


def main():
    a, b = sys.argv[1], sys.argv[2]
    for name in ("results.jsonl", "summary.json"):
        da, db = documents(f"{a}/{name}"), documents(f"{b}/{name}")
        if da != db:
            first = next((i for i, (x, y) in enumerate(zip(da, db)) if x != y), min(len(da), len(db)))
            print(f"{name} differs at document {first + 1} ({len(da)} vs {len(db)} documents):")
            print(f"  {a}: {da[first][:300] if first < len(da) else '(none)'}")
            print(f"  {b}: {db[first][:300] if first < len(db) else '(none)'}")
            return 1
    print(f"same results.jsonl and summary.json (but host timing) in {a} and {b}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
