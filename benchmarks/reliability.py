"""Reliability soak: crash points, random kills, damaged and truncated logs, fuzzed RDF and query parameters.

    .venv/bin/python benchmarks/reliability.py [--days 3] [--corruptions 500] [--truncations 100]
                                               [--fuzz 10000] [--kills 20] [--seed 0] [--json]

or from Python: ``from benchmarks.reliability import run; figures = run(corruptions=50)`` (tests/kb/
test_reliability.py runs a small one as part of the test suite).

What each part does, and what counts as a failure:

* **crash points**: ingest (new log, re-ingest), load, forget, learn and onto add-class, each killed at
  every write boundary in turn (``kb.crashpoints``: ``os._exit`` at the Nth, like kill -9); the store,
  opened again, must equal the state before or after the command, with no staging graph, journal entry
  or orphan bulk-load file.
* **random kills**: ``tidykb ingest`` of every log in a child process, ``SIGKILL`` after a random delay;
  every log's graph must then be absent or whole (its detections exactly those of a clean ingest).
* **corruptions**: a real sim log (``sim.record.record_days``) with a random damage (a flipped byte,
  overwritten bytes, a zeroed length, a changed opcode, anywhere in the file). Strict ingest must refuse
  it, or read exactly the intact log's detections (a byte nobody reads); it must refuse every file the
  official mcap reader refuses. ``--recover`` must keep the log's identity and only detections of the
  intact log, each once, and re-ingesting the salvage over the intact log must leave one graph.
* **truncations**: the same log cut at a random offset: strict refuses; recover as above.
* **fuzz**: mutated Turtle, N-Triples, JSON-LD and RDF/XML documents through ``parse_rdf`` (only
  ``InputError`` may come out, never another exception), and random strings, injections and numbers bound
  to every shipped query's parameters (``UsageError`` or a result; the store unchanged).

Two counts of detections a salvage did not keep: "in damaged records" are those the damage itself
destroyed (an ingest of the intact log without the messages of the records the damage touches, or that a
truncation cut, does not have them either: `surviving`); "lost" are those the salvage dropped although
every message they need is intact (must be zero, as must "doubled": detections a salvage wrote twice or
that the intact log does not have).
"""
from __future__ import annotations

import argparse
import json
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from pyoxigraph import CanonicalizationAlgorithm, Dataset, NamedNode, RdfFormat  # noqa: E402

from kb import crashpoints, graphs  # noqa: E402
from kb.errors import InputError, TidyKBError  # noqa: E402
from kb.ingest import IngestOptions, LabelMap, LogError, build_log_graph, ingest  # noqa: E402
from kb.ingest.testing import official_reader_accepts, top_level_records  # noqa: E402
from kb.store import open_store, parse_rdf  # noqa: E402

DETECTION = b"/detection/"


@dataclass
class Part:
    name: str
    trials: int = 0
    failures: int = 0
    detected: int = 0          # damage refused by strict ingest
    destroyed: int = 0         # detections the damaged or cut records held (or needed): expected losses
    lost: int = 0              # detections a salvage dropped with every message they need intact
    doubled: int = 0           # detections written twice or not in the intact log
    seconds: float = 0.0
    examples: list[str] = field(default_factory=list)

    def fail(self, text: str) -> None:
        self.failures += 1
        if len(self.examples) < 5:
            self.examples.append(text[:300])


# -- logs and their reference -----------------------------------------------------------------------------
def record_logs(out: Path, days: int, seed: int) -> list[Path]:
    from sim.record import record_days

    return list(record_days(out, days=days, seed=seed, mode="fast").files)


def labels() -> LabelMap:
    from kb.bootstrap import ensure_ontology

    scratch = open_store("memory:")
    ensure_ontology(scratch)
    return LabelMap.from_store(scratch)


def detections(ntriples: bytes) -> list[bytes]:
    """The detection IRIs of a log's text, one per detection (each appears as the subject of its type)."""
    return [line.split(b" ", 1)[0] for line in ntriples.split(b"\n")
            if DETECTION in line[:200] and line.endswith(b"<https://w3id.org/tidykb/ontology#Detection> .")]


# -- damage --------------------------------------------------------------------------------------------------
def touched(data: bytes, start: int, end: int) -> list[tuple[int, int]]:
    """The byte ranges of the top-level records of an intact log that bytes [start, end) fall in (none for
    the magic)."""
    return [(o, o + 9 + n) for o, _, n in top_level_records(data) if o < end and start < o + 9 + n]


def cut_off(data: bytes, cut: int) -> list[tuple[int, int]]:
    """The byte ranges of the records a cut at ``cut`` removes or leaves partial."""
    return [(o, o + 9 + n) for o, _, n in top_level_records(data) if o + 9 + n > cut]


def surviving(path: Path, lab: LabelMap, destroyed: list[tuple[int, int]]) -> list[bytes]:
    """The detections a strict ingest of the intact log at ``path`` keeps when the messages held in the
    ``destroyed`` byte ranges are left out, with the indices they have in the intact log: what a salvage of
    the damaged log can and must keep (TF, depth and camera info that the damage took are missing here too)."""
    import importlib

    ingest_module = importlib.import_module("kb.ingest.ingest")  # the module (kb.ingest.ingest is also its function)

    def gone(offset: int) -> bool:
        return any(a <= offset < b for a, b in destroyed)

    class Without:
        def __init__(self, reader):
            self._reader = reader

        def __getattr__(self, name):
            return getattr(self._reader, name)

        def __iter__(self):
            return (m for m in self._reader if not gone(m.offset))

    real = ingest_module.open_log
    ingest_module.open_log = lambda p, *, recover=False: Without(real(p, recover=recover))
    try:
        return detections(build_log_graph(path, lab).ntriples)
    finally:
        ingest_module.open_log = real


def damage(data: bytes, rng: random.Random) -> tuple[str, tuple[int, int], bytes]:
    """A random damage of ``data``: its description, the byte range it changed, the damaged bytes."""
    out = bytearray(data)
    n = 1
    kind = rng.choice(("flip", "overwrite", "zero length", "opcode", "flip in chunk"))
    records = top_level_records(data)
    if kind == "flip":
        at = rng.randrange(len(out))
        out[at] ^= 1 << rng.randrange(8)
    elif kind == "overwrite":
        at = rng.randrange(len(out))
        n = rng.randint(1, 8)
        out[at:at + n] = bytes(rng.randrange(256) for _ in range(n))[:len(out) - at]
    elif kind == "zero length":
        at = rng.choice(records)[0]
        out[at + 1:at + 9] = b"\0" * 8
        n = 9
    elif kind == "opcode":
        at = rng.choice(records)[0]
        out[at] = rng.choice([b for b in range(256) if b != out[at]])
    else:
        chunks = [r for r in records if r[1] == 0x06] or records
        at0, _, length = rng.choice(chunks)
        at = at0 + 9 + rng.randrange(max(length, 1))
        out[at] ^= 1 << rng.randrange(8)
    return f"{kind} at {at}", (at, at + n), bytes(out)


def check_damaged(part: Part, path: Path, what: str, reference: dict, lab: LabelMap, destroyed: list[tuple[int, int]],
                  *, truncated: bool, with_store: bool) -> None:
    part.trials += 1
    intact_ids = reference["ids"]
    expected = set(intact_ids)
    if destroyed:  # many damages touch the same records (a sim day is one chunk): each reference once
        key = tuple(destroyed)
        if key not in reference["surviving"]:
            reference["surviving"][key] = set(surviving(reference["path"], lab, destroyed))
        expected = reference["surviving"][key]
    part.destroyed += len(set(intact_ids) - expected)
    official = official_reader_accepts(path)
    try:
        built = build_log_graph(path, lab)
        ids = detections(built.ntriples)
        if truncated:
            part.fail(f"{what}: strict ingest accepted a truncated log")
        elif sorted(ids) != sorted(intact_ids) or built.report.log_id != reference["log_id"]:
            part.fail(f"{what}: strict ingest accepted damage that changed the log "
                      f"({len(ids)} vs {len(intact_ids)} detections)")
        elif not official:
            part.fail(f"{what}: the official mcap reader refuses it, strict ingest took it")
    except LogError:
        part.detected += 1
    except Exception as err:  # noqa: BLE001 - anything else is a failure
        part.fail(f"{what}: strict: {type(err).__name__}: {err}")
    try:
        salvaged = build_log_graph(path, lab, IngestOptions(recover=True))
    except LogError as err:
        part.lost += len(expected)  # refused: nothing kept, although these were intact
        if expected:
            part.fail(f"{what}: recover refused it ({err}), {len(expected)} detections intact")
        return
    except Exception as err:  # noqa: BLE001
        part.fail(f"{what}: recover: {type(err).__name__}: {err}")
        return
    kept = detections(salvaged.ntriples)
    extra = len(kept) - len(set(kept)) + len(set(kept) - set(intact_ids))
    part.doubled += extra
    dropped = expected - set(kept)
    part.lost += len(dropped)
    if dropped:
        part.fail(f"{what}: recover dropped {len(dropped)} detections whose messages are intact")
    if extra:
        part.fail(f"{what}: recover wrote {extra} detections twice or not in the intact log")
    if kept and salvaged.report.log_id != reference["log_id"]:
        part.fail(f"{what}: the salvage has another identity ({salvaged.report.log_id})")
    if with_store:
        # Over the intact log, a salvage is refused (never written over a fuller copy); into a store of its
        # own it is the same log, which a clean ingest of the intact file then replaces: one graph.
        store = reference["store"]
        try:
            if ingest(store, path, IngestOptions(recover=True), lab).data_lost:
                part.fail(f"{what}: a salvage was written over the intact log")
        except InputError:
            pass  # refused (a damage nothing reads, in padding, is read as the intact log and written)
        fresh = open_store("memory:")
        try:
            ingest(fresh, path, IngestOptions(recover=True), lab)
        except LogError:
            pass
        ingest(fresh, reference["path"], IngestOptions(), lab)
        for name, s in (("over the intact log", store), ("then the intact log", fresh)):
            episodic = [g for g in s.graphs() if graphs.is_episodic(g)]
            if len(episodic) != 1:
                part.fail(f"{what}: {len(episodic)} graphs for one log after the salvage {name}")
                part.doubled += 1


def damage_part(name: str, logs: list[Path], n: int, rng: random.Random, lab: LabelMap, work: Path, *,
                truncate: bool) -> Part:
    part = Part(name)
    started = time.perf_counter()
    refs = {}
    for log in logs:
        built = build_log_graph(log, lab)
        store = open_store("memory:")
        ingest(store, log, IngestOptions(), lab)
        refs[log] = {"ids": detections(built.ntriples), "log_id": built.report.log_id, "store": store, "path": log,
                     "surviving": {}}
    for i in range(n):
        log = rng.choice(logs)
        data = log.read_bytes()
        if truncate:
            cut = rng.randrange(8, len(data) - 1)
            what, bad, destroyed = f"{log.name} cut at {cut}", data[:cut], cut_off(data, cut)
        else:
            kind, at, bad = damage(data, rng)
            what, destroyed = f"{log.name}: {kind}", touched(data, *at)
        path = work / "damaged" / log.name  # the same name: the same log, damaged
        path.parent.mkdir(exist_ok=True)
        path.write_bytes(bad)
        check_damaged(part, path, what, refs[log], lab, destroyed, truncated=truncate, with_store=i % 10 == 0)
    part.seconds = time.perf_counter() - started
    return part


# -- crashes -----------------------------------------------------------------------------------------------
def state(location: Path, loose: tuple[NamedNode, ...] = ()) -> tuple:
    store = open_store(location)
    try:
        left = [g.value for g in store.native.named_graphs()
                if isinstance(g, NamedNode) and g.value.startswith(graphs.STAGING_PREFIX)]
        orphans = list(location.glob("bulk-*.sst"))
        dataset = Dataset(q for q in store.quads() if q.graph_name not in loose)
        dataset.canonicalize(CanonicalizationAlgorithm.UNSTABLE)
        return dataset, tuple(store.count(g) for g in loose), tuple(left), len(orphans)
    finally:
        store.close()


def base_store(work: Path, logs: list[Path]) -> Path:
    from kb.bootstrap import ensure_ontology
    from kb.ingest import ingest_many
    from reasoner.semantic.map import export_semantic_map

    location = work / "base"
    store = open_store(location)
    try:
        ensure_ontology(store)
        export_semantic_map(store)
        ingest_many(store, logs[:-1])
    finally:
        store.close()
    return location


def crash_part(work: Path, logs: list[Path]) -> Part:
    part = Part("crash points")
    started = time.perf_counter()
    base = base_store(work, logs)
    ttl = work / "extra.ttl"
    ttl.write_text("@prefix tidy: <https://w3id.org/tidykb/ontology#> .\n"
                   "<https://w3id.org/tidykb/id/mug7> a tidy:Cup .\n", encoding="utf-8")
    commands = {
        "ingest a new log": ["ingest", str(logs[-1])],
        "re-ingest a log": ["ingest", str(logs[0])],
        "ingest every log": ["ingest", *map(str, logs)],
        "load": ["load", str(ttl), "--graph", "file/extra"],
        "forget": ["forget", str(logs[0])],
        "learn": ["learn"],
        "onto add-class": ["onto", "add-class", "Mug", "--parent", "Drinkware"],
    }
    for name, args in commands.items():
        loose = (graphs.PLACEMENT,) if name == "learn" else ()
        before = state(base, loose)
        after_dir = work / "after"
        shutil.rmtree(after_dir, ignore_errors=True)
        shutil.copytree(base, after_dir)
        seen = crashpoints.boundaries(["--store", str(after_dir), *args], str(work / "trace"))
        after = state(after_dir, loose)
        for n in range(1, len(seen) + 1):
            part.trials += 1
            crashed = work / "crashed"
            shutil.rmtree(crashed, ignore_errors=True)
            shutil.copytree(base, crashed)
            code = crashpoints.run_forked(["--store", str(crashed), *args], n)
            got = state(crashed, loose)
            if code != crashpoints.CRASH_EXIT:
                part.fail(f"{name}: boundary {n} ({seen[n - 1]}) not reached (exit {code})")
            elif got[2] or got[3]:
                part.fail(f"{name}: boundary {n} ({seen[n - 1]}): left {got[2]} and {got[3]} orphan files")
            elif got[:2] != before[:2] and got[:2] != after[:2] and name != "ingest every log":
                part.fail(f"{name}: boundary {n} ({seen[n - 1]}): neither before nor after")
            elif name == "ingest every log" and not _logs_whole(crashed, after_dir):
                part.fail(f"{name}: boundary {n} ({seen[n - 1]}): a log's graph is partly written")
    part.seconds = time.perf_counter() - started
    return part


def _graph_sets(location: Path) -> dict[str, frozenset]:
    store = open_store(location)
    try:
        return {g.value: frozenset(str(q) for q in store.quads(g)) for g in store.graphs() if graphs.is_episodic(g)}
    finally:
        store.close()


def _logs_whole(location: Path, reference: Path) -> bool:
    got, want = _graph_sets(location), _graph_sets(reference)
    return all(g in want and content == want[g] for g, content in got.items())


def kill_part(work: Path, logs: list[Path], n: int, rng: random.Random) -> Part:
    """``tidykb ingest`` of every log, SIGKILLed after a random delay (up to the time a full run takes)."""
    part = Part("random kills")
    started = time.perf_counter()
    reference = work / "kill-reference"
    shutil.rmtree(reference, ignore_errors=True)
    argv = [sys.executable, "-m", "tidykb.cli", "-q", "--store"]
    t = time.perf_counter()
    subprocess.run([*argv, str(reference), "ingest", *map(str, logs)], check=True, cwd=ROOT)
    full = time.perf_counter() - t
    for _ in range(n):
        part.trials += 1
        location = work / "killed"
        shutil.rmtree(location, ignore_errors=True)
        child = subprocess.Popen([*argv, str(location), "ingest", *map(str, logs)], cwd=ROOT,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(rng.uniform(0.3, full))
        child.send_signal(signal.SIGKILL)
        child.wait()
        if not location.exists():
            continue
        got = state(location)
        if got[2] or got[3]:
            part.fail(f"kill: left staging graphs {got[2]} or {got[3]} orphan files")
        elif not _logs_whole(location, reference):
            part.fail("kill: a log's graph is partly written")
    part.seconds = time.perf_counter() - started
    return part


# -- fuzz ---------------------------------------------------------------------------------------------------
SEEDS = {
    RdfFormat.TURTLE: b'@prefix tidy: <https://w3id.org/tidykb/ontology#> .\n<https://w3id.org/tidykb/id/d1> a '
                      b'tidy:Detection ; tidy:confidence "0.5"^^<http://www.w3.org/2001/XMLSchema#double> ;\n'
                      b' tidy:label "cup"@en, """two\nlines""" ; tidy:part [ tidy:name "x" ] .\n',
    RdfFormat.N_TRIPLES: b'<http://e/a> <http://e/p> "1"^^<http://www.w3.org/2001/XMLSchema#integer> .\n'
                         b'_:b <http://e/p> "caf\\u00e9"@fr .\n',
    RdfFormat.JSON_LD: b'{"@context": {"e": "http://e/"}, "@id": "e:a", "e:p": [{"@value": 1}, {"@id": "e:b",'
                       b' "e:q": {"@list": ["x", "y"]}}]}',
    RdfFormat.RDF_XML: b'<?xml version="1.0"?><rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#"'
                       b' xmlns:e="http://e/"><rdf:Description rdf:about="http://e/a"><e:p>1</e:p>'
                       b'<e:q rdf:resource="http://e/b"/></rdf:Description></rdf:RDF>',
}
TOKENS = [b"<", b">", b"{", b"}", b"[", b"]", b'"', b"'", b"\\", b"\x00", b"\xff", b"@", b"^^", b"_:", b".",
          b";", b",", b"<<(", b")>>", b"\n", b"\\u0000", b"\xed\xa0\x80", b"#", b"&", b"<!--", b"]]>"]


def mutate(data: bytes, rng: random.Random) -> bytes:
    out = bytearray(data)
    for _ in range(rng.randint(1, 4)):
        op = rng.randrange(4)
        at = rng.randrange(len(out) + 1)
        if op == 0 and out:
            out[min(at, len(out) - 1)] = rng.randrange(256)
        elif op == 1:
            out[at:at] = rng.choice(TOKENS) * rng.randint(1, 3)
        elif op == 2:
            del out[at:at + rng.randint(1, 10)]
        else:
            out = out[:at] if rng.random() < 0.5 else out + out[at:]
    return bytes(out)


def fuzz_rdf_part(n: int, rng: random.Random) -> Part:
    part = Part("fuzzed RDF")
    started = time.perf_counter()
    target = NamedNode("https://w3id.org/tidykb/graph/file/fuzz")
    for _ in range(n):
        fmt = rng.choice(list(SEEDS))
        data = mutate(SEEDS[fmt], rng)
        part.trials += 1
        try:
            parse_rdf(data, fmt, graph=target)
        except InputError as err:
            part.detected += 1
            if "\n" in str(err) or len(str(err)) > 1000:
                part.fail(f"{fmt.name}: an error of {len(str(err))} characters or several lines")
        except Exception as err:  # noqa: BLE001
            part.fail(f"{fmt.name}: {type(err).__name__}: {err} on {data[:80]!r}")
    part.seconds = time.perf_counter() - started
    return part


PARAM_VALUES = ["", " ", "tidy:Cup", "tidy:", "bottle", "x> } ; DROP ALL ; #", '" } DROP ALL #', "\\", "\n",
                "<http://e/a b>", "2026-01-05T00:00:00Z", "2026-13-45T99:99:99Z", "NaN", "inf", "-1", "1e999",
                str(2**63), "0", "monday", "🍵", "a" * 5000, "?x", "$cls", "<<( <a> <b> <c> )>>"]


def fuzz_params_part(n: int, rng: random.Random, store_location: Path) -> Part:
    """Random values for every parameter of every shipped query, run on a real store (read-only: an update
    query is bound but not run); the store must be unchanged and only TidyKBErrors may come out."""
    from kb.queries import load_query, query_names

    part = Part("fuzzed parameters")
    started = time.perf_counter()
    store = open_store(store_location)
    try:
        before = store.count()
        names = query_names()
        for _ in range(n):
            query = load_query(rng.choice(names))
            params = {}
            for p in query.parameters.values():
                if p.required or rng.random() < 0.5:
                    params[p.name] = rng.choice(PARAM_VALUES) if rng.random() < 0.8 else mutate(
                        rng.choice(PARAM_VALUES).encode() or b"x", rng).decode("utf-8", "replace")
            part.trials += 1
            try:
                sparql = query.bind(**params)
                if not query.is_update:
                    store.query(sparql)
            except TidyKBError:
                part.detected += 1
            except Exception as err:  # noqa: BLE001
                part.fail(f"{query.name} {params}: {type(err).__name__}: {err}")
        if store.count() != before:
            part.fail("a query changed the store")
    finally:
        store.close()
    part.seconds = time.perf_counter() - started
    return part


# -- the whole soak -----------------------------------------------------------------------------------------
def run(*, days: int = 3, corruptions: int = 500, truncations: int = 100, fuzz: int = 10_000, kills: int = 20,
        crash_points: bool = True, seed: int = 0, work: Path | None = None) -> list[Part]:
    rng = random.Random(seed)
    own = work is None
    work = Path(tempfile.mkdtemp(prefix="tidykb-reliability-")) if own else work
    try:
        logs = record_logs(work / "logs", days, seed)
        lab = labels()
        parts = []
        if crash_points:
            parts.append(crash_part(work, logs))
        if kills:
            parts.append(kill_part(work, logs, kills, rng))
        parts.append(damage_part("corruptions", logs, corruptions, rng, lab, work, truncate=False))
        parts.append(damage_part("truncations", logs, truncations, rng, lab, work, truncate=True))
        parts.append(fuzz_rdf_part(fuzz * 3 // 4, rng))
        location = base_store(work, logs) if not (work / "base").exists() else work / "base"
        parts.append(fuzz_params_part(fuzz - fuzz * 3 // 4, rng, location))
        return parts
    finally:
        if own:
            shutil.rmtree(work, ignore_errors=True)


def table(parts: list[Part]) -> str:
    lines = ["| part | trials | failures | refused / detected | detections in damaged records | detections lost "
             "| doubled | seconds |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for p in parts:
        lines.append(f"| {p.name} | {p.trials:,} | {p.failures} | {p.detected:,} | {p.destroyed:,} | {p.lost:,} "
                     f"| {p.doubled} | {p.seconds:.1f} |")
    return "\n".join(lines)


def write_results(parts: list[Part], argv: list[str]) -> None:
    """The table as benchmarks/results/reliability.md, and as the reliability section of latest.md."""
    from benchmarks.common import machine_line, write_section

    body = (f"## Reliability soak\n\n`benchmarks/reliability.py {' '.join(argv)}` ({machine_line()}, "
            f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())})\n\n{table(parts)}\n")
    for p in parts:
        for example in p.examples:
            body += f"\n- {p.name}: {example}"
    write_section("reliability", body)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--days", type=int, default=3)
    parser.add_argument("--corruptions", type=int, default=500)
    parser.add_argument("--truncations", type=int, default=100)
    parser.add_argument("--fuzz", type=int, default=10_000)
    parser.add_argument("--kills", type=int, default=20)
    parser.add_argument("--no-crash-points", action="store_true")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--no-write", action="store_true", help="do not write benchmarks/results")
    args = parser.parse_args(argv)
    parts = run(days=args.days, corruptions=args.corruptions, truncations=args.truncations, fuzz=args.fuzz,
                kills=args.kills, crash_points=not args.no_crash_points, seed=args.seed)
    if args.json:
        print(json.dumps([asdict(p) for p in parts], indent=1))
    else:
        print(table(parts))
        for p in parts:
            for example in p.examples:
                print(f"  {p.name}: {example}")
    if not args.no_write:
        write_results(parts, sys.argv[1:] if argv is None else argv)
    return 1 if any(p.failures or p.doubled or p.lost for p in parts) else 0


if __name__ == "__main__":
    sys.exit(main())
