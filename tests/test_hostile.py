"""Recording survives the real world: non-deterministic models, kills, hostile bytes, secrets.

Each test names the failure it guards against. The recordings go through the real openai SDK
(and, where a protocol matters, the anthropic and google-genai SDKs) against serve-baseline,
with `reply_hook` planting whatever a hostile or broken provider could send.
"""

from __future__ import annotations

import gzip
import hashlib
import json
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from site_runs import unverified_copy

from benchmark.cassettes import canonical_json, cassette_interactions
from benchmark.cli import main
from benchmark.errors import BadInputError
from benchmark.limits import MAX_BODY_BYTES
from benchmark.providers.base import ModelReply
from benchmark.providers.baseline_server import BaselineServer, FaultConfig
from benchmark.providers.retry import RetryPolicy
from benchmark.recording.record import record_run
from benchmark.recording.replay import replay_run
from benchmark.runs.config import PRESETS, RunConfig
from benchmark.sealing import seal_run
from benchmark.secrets import DUMMY_KEY, find_secret
from benchmark.verify import VerifyError, verify_run

ROOT = Path(__file__).resolve().parents[1]
FAST = RetryPolicy(max_retries=3, backoff_base_s=0.01, backoff_max_s=0.02,
                   retry_after_cap_s=0.02, timeout_s=2.0)


def cfg(**kw) -> RunConfig:
    kw.setdefault("model", "openai:baseline-greedy")
    kw.setdefault("problems", ("easy", "wall", "rand-k2-03"))
    kw.setdefault("trials", 1)
    kw.setdefault("max_feedback", 2)
    return RunConfig(**kw)


def record(tmp_path: Path, config: RunConfig, url: str, run_id: str = "r", **kw) -> dict:
    return record_run(config, run_id=run_id, base_url=url, cassettes=tmp_path / "cassettes",
                      out=tmp_path / "runs" / run_id, policy=kw.pop("policy", FAST), **kw)


def run_cli(capsys, *args: str) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main(list(args))
    out = capsys.readouterr()
    return exc.value.code, out.out, out.err


def files(folder: Path) -> set[str]:
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()}


# --- 1, 3: a resumed run from a non-deterministic model is sealed with exactly what it uses ----


def test_resuming_an_error_episode_of_a_non_deterministic_model_verifies(tmp_path):
    # One 400 (not retried) ends the first episode `error`; the rest succeed. The model varies
    # its replies, so the resumed episode's exchanges are new and the old ones are left over.
    faults = FaultConfig(rate=1.0, seed=0, kinds=("400",), max_faults=1)
    with BaselineServer(faults=faults, vary_replies=True) as server:
        url = server.start()
        first = record(tmp_path, cfg(), url)
        assert [e["outcome"] for e in first["episodes"]][0] == "error"
        folder = tmp_path / "cassettes" / "r"
        before = files(folder)
        resumed = record(tmp_path, cfg(), url, resume=True)
    assert resumed["episodes"][0]["outcome"] != "error"
    after = files(folder)
    old_error_exchange = before - after
    assert any(name.startswith("interactions/") for name in old_error_exchange)
    assert verify_run(folder)["episodes"] == 3  # nothing unreferenced was sealed


def test_a_kill_during_an_atomic_write_leaves_nothing_that_is_sealed(tmp_path):
    with BaselineServer() as server:
        url = server.start()
        record(tmp_path, cfg(problems=("easy",)), url)
        folder = tmp_path / "cassettes" / "r"
        # What a kill between mkstemp and rename leaves, plus exchanges of an abandoned attempt.
        (folder / "easy" / ".trial-0.json.gz.k3j2l1.tmp").write_bytes(b"half")
        (folder / "interactions" / ("0" * 64 + ".json.gz")).write_bytes(gzip.compress(b"{}"))
        record(tmp_path, cfg(problems=("easy",)), url, resume=True)  # complete: re-sealed
    assert not list(folder.rglob("*.tmp"))
    assert not (folder / "interactions" / ("0" * 64 + ".json.gz")).exists()
    verify_run(folder)


def test_pruning_never_removes_a_file_hintbench_does_not_write(tmp_path):
    with BaselineServer() as server:
        url = server.start()
        record(tmp_path, cfg(problems=("easy",)), url)
        folder = tmp_path / "cassettes" / "r"
        (folder / "notes.json").write_text("{}")
        record(tmp_path, cfg(problems=("easy",)), url, resume=True)
    assert (folder / "notes.json").exists()  # left for verify to refuse
    with pytest.raises(VerifyError, match="notes.json is not used by any episode"):
        verify_run(folder)


# --- 4: a lone surrogate in a reply -------------------------------------------------------------


def _surrogate(reply: ModelReply, ctx) -> ModelReply:  # type: ignore[no-untyped-def]
    return ModelReply("odd \ud800 text\n" + reply.text, reply.usage, reply.latency_s,
                      reply.model_reported, reply.extra)


@pytest.mark.parametrize("protocol", ["paper", "chat"])
def test_a_lone_surrogate_is_recorded_replayed_and_verified_consistently(protocol, tmp_path):
    config = cfg(protocol=protocol, problems=("easy", "wall"))
    with BaselineServer(reply_hook=_surrogate) as server:
        doc = record(tmp_path, config, server.start())
    assert doc["status"] == "complete"
    folder = tmp_path / "cassettes" / "r"
    transcript = json.loads((tmp_path / "runs" / "r" / "episodes" / "easy" / "trial-0.json")
                            .read_text(encoding="utf-8"))
    assert transcript["turns"][0]["response"].startswith("odd \ufffd text")
    # The cassette keeps the bytes as received: the JSON escape, not U+FFFD.
    [first, *_] = cassette_interactions(folder / "easy" / "trial-0.json.gz")
    assert "\\ud800" in first["response"]["body"]["string"]
    replayed = replay_run(folder, out=tmp_path / "replay")
    assert replayed["episodes"] == doc["episodes"]
    assert verify_run(folder)["episodes"] == 2


# --- 5, 11: the secret scan -----------------------------------------------------------------

KEYS = {
    "openai": "sk-proj-" + "Ab3" * 10,
    "anthropic": "sk-ant-api03-" + "Zx9_" * 8,
    "google": "AIza" + "Qw7-" * 9,
    "aws": "AKIA" + "IOSFODNN7EXAMPLE",
    "github": "ghp_" + "a1B2" * 10,
    "hf": "hf_" + "Kq8" * 12,
}
PLANTED = [
    (KEYS["openai"], "an OpenAI key"),
    ("\n" + KEYS["openai"], "an OpenAI key"),  # after a JSON escape: `\nsk-proj-...` raw
    ("\t" + KEYS["anthropic"], "an Anthropic key"),
    (KEYS["anthropic"], "an Anthropic key"),  # never labelled OpenAI-style
    ("\n" + KEYS["google"], "a Google API key"),
    (KEYS["google"], "a Google API key"),
    (KEYS["aws"], "an AWS access key"),
    ("\n" + KEYS["aws"], "an AWS access key"),
    (KEYS["github"], "a GitHub token"),
    ("github_pat_" + "x" * 30, "a GitHub token"),
    (KEYS["hf"], "a Hugging Face token"),
    ("\n" + KEYS["hf"], "a Hugging Face token"),
    ("Bearer " + "t0k3n" * 5, "a bearer token"),
    ("\nBearer " + "t0k3n" * 5, "a bearer token"),
    ("cookie: session=abcdef123", "a cookie"),
    ("\ncookie: session=abcdef123", "a cookie"),
    ("set-cookie=abcdef123", "a cookie"),
    ('{"Authorization": "x"}', "an API-key header"),
    ("https://x.example/v1?key=" + "k" * 20, "a key in a URL"),
    ("\\u0073k-proj-" + "Ab3" * 10, "an OpenAI key"),  # escaped in the JSON text itself
    # After a digit, and behind URL encoding: a quote (%22), a space (%20), an equals sign (%3D).
    ("v2" + KEYS["openai"], "an OpenAI key"),
    ("%22" + KEYS["openai"], "an OpenAI key"),
    ("Bearer%20" + KEYS["openai"], "an OpenAI key"),
    ("Authorization%3A%20Bearer%20" + "t0k3n" * 5, "a bearer token"),
    ("token%3D" + KEYS["anthropic"], "an Anthropic key"),
    ("%2522" + KEYS["google"], "a Google API key"),  # encoded twice
    # In a URL's query string.
    ("https://x.example/v1/models?api_key=" + "k9" * 10, "a key in a URL"),
    ("https://x.example/v1?alt=json&access_token=" + "ya29." + "x" * 20, "a key in a URL"),
    # Split by characters that show as nothing.
    ("sk-abcdefghij\u200bklmnopqrstuvwx", "an OpenAI key"),
    ("s\u200bk-proj-" + "Ab3" * 10, "an OpenAI key"),
    ("AKIA\u2060IOSFODNN7EXAMPLE", "an AWS access key"),
    ("ghp_" + "a1B2" * 5 + "\u00ad" + "a1B2" * 5, "a GitHub token"),
    ("sk-abcdefghij%E2%80%8Bklmnopqrstuvwx", "an OpenAI key"),
    ("AIza" + "Qw7-" * 4 + "\ufeff" + "Qw7-" * 5, "a Google API key"),
]


def _plant(folder: Path, text: str, *, raw: bool = False, utf8: bool = False) -> None:
    """Put `text` into the first response of the run, reseal: a consistent, malicious run.
    `utf8`: the response body keeps non-ASCII characters as raw UTF-8, not as JSON escapes."""
    cassette = folder / "easy" / "trial-0.json.gz"
    refs = json.loads(gzip.decompress(cassette.read_bytes()))["interactions"]
    blob = folder / "interactions" / f"{refs[0]}.json.gz"
    data = json.loads(gzip.decompress(blob.read_bytes()))
    body = json.loads(data["response"]["body"]["string"])
    body["choices"][0]["message"]["content"] = text + " " + body["choices"][0]["message"]["content"]
    data["response"]["body"]["string"] = json.dumps(body, ensure_ascii=not utf8)
    blob_text = canonical_json(data)
    if utf8:
        blob_text = json.dumps(data, ensure_ascii=False, sort_keys=True, separators=(",", ":"))
    if raw:  # write the escape sequence itself into the stored JSON text
        blob_text = blob_text.replace("\\\\u0073k-", "\\u0073k-")
    encoded = blob_text.encode("utf-8")
    sha = hashlib.sha256(encoded).hexdigest()
    (folder / "interactions" / f"{sha}.json.gz").write_bytes(gzip.compress(encoded))
    blob.unlink()
    refs[0] = sha
    cassette.write_bytes(gzip.compress(json.dumps(
        {"format": "hintbench-cassette", "version": 1, "interactions": refs}).encode()))
    seal_run(folder)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("hostile")
    with BaselineServer() as server:
        record(tmp, cfg(problems=("easy",), hints=PRESETS["all"], preset="all"), server.start(),
               run_id="good")
    return tmp / "cassettes" / "good"


@pytest.fixture
def run(recorded, tmp_path) -> Path:
    return unverified_copy(recorded, tmp_path)


@pytest.mark.parametrize(("secret", "label"), PLANTED, ids=[f"s{i}" for i in range(len(PLANTED))])
def test_every_planted_secret_variant_is_refused_with_its_label(run, secret, label):
    _plant(run, secret, raw=secret.startswith("\\u"))
    with pytest.raises(VerifyError, match=f"looks like {label}"):
        verify_run(run)


INVISIBLE = [p for p in PLANTED if any(c in p[0] for c in "\u200b\u2060\u00ad\ufeff")]


@pytest.mark.parametrize(("secret", "label"), INVISIBLE,
                         ids=[f"raw{i}" for i in range(len(INVISIBLE))])
def test_a_key_split_by_an_invisible_character_in_raw_utf8_is_refused(run, secret, label):
    """The same keys with the invisible character stored as UTF-8 bytes, not as an escape."""
    _plant(run, secret, utf8=True)
    blob_bytes = b"".join(gzip.decompress(p.read_bytes())
                          for p in (run / "interactions").glob("*.json.gz"))
    assert secret.encode("utf-8") in blob_bytes  # stored raw, so the raw text is split
    with pytest.raises(VerifyError, match=f"looks like {label}"):
        verify_run(run)


@pytest.mark.parametrize("text", [
    "the shelf_" + "a" * 40,  # hf_ inside a word
    "AKIA is a prefix of AWS keys, like AKIAEXAMPLE",  # AKIA in prose
    "Bearer " + DUMMY_KEY,  # an echoed dummy key
    "Authorization: Bearer " + DUMMY_KEY,
    "task-runner",  # "sk-" inside a word
    "desk-" + "a" * 30,
    "https://x.example/v1?key=REDACTED",  # what hintbench's own redaction leaves
    "https://x.example/v1?token=" + DUMMY_KEY,
    "100% of 20+ problems solved",  # URL decoding ordinary text finds nothing in it
])
def test_ordinary_text_is_not_taken_for_a_secret(text):
    assert find_secret(text) is None


def test_the_fast_candidate_scan_finds_every_planted_variant_and_its_case_changes():
    """In the form the key is disguised in, or once `disguises` has undone it (a key split by
    an invisible character shows no candidate until the character is gone)."""
    from benchmark.secrets import _CANDIDATE, disguises, may_hide_a_secret

    for secret, _ in PLANTED:
        for text in (secret, secret.upper(), secret.lower(), secret.swapcase(),
                     "x" + secret + "y", "é " + secret):
            views = disguises(text)
            assert any(may_hide_a_secret(v) for v in views), text
            for view in views:
                assert may_hide_a_secret(view) == (_CANDIDATE.search(view) is not None)


def test_no_latin1_character_folds_to_ascii_so_latin1_text_takes_the_fast_scan():
    """The fast scan covers text below U+0100 (binary files read as Latin-1): that is exact
    only because none of U+0080..U+00FF lowers to ASCII or matches ASCII case-blind."""
    import re
    import string

    from benchmark.secrets import _CANDIDATE, _is_latin1, find_secret, may_hide_a_secret

    for code in range(0x80, 0x100):
        ch = chr(code)
        assert not any(c.isascii() for c in ch.lower()), hex(code)
        assert not any(re.fullmatch("(?i)" + re.escape(a), ch) for a in string.printable), \
            hex(code)
    blob = bytes(range(256)).decode("latin-1") * 4
    assert _is_latin1(blob) and not _is_latin1(blob + "\u0131")
    planted = blob + "sk-proj-" + "A" * 30 + blob
    assert may_hide_a_secret(planted) and find_secret(planted) is not None
    assert may_hide_a_secret(blob) == (_CANDIDATE.search(blob) is not None)


def test_non_ascii_text_falls_back_to_the_case_folding_regex():
    from benchmark.secrets import find_secret, may_hide_a_secret

    # re's IGNORECASE matches the dotless i (U+0131) with "i": lower() alone would miss it.
    assert may_hide_a_secret('"author\u0131zation":')
    assert find_secret('{"Author\u0131zation": "x"}')


@settings(max_examples=300, deadline=None)
@given(st.lists(st.sampled_from(["sk-", "SK-", "AIza", "akIa", "ASIA", "ghp_", "GHS_", "gho_",
                                 "github_PAT_", "hf_", "HF_", "Bearer", "cOOkie", "key=",
                                 "KEY=", "Authorization", "x-API-key", "X-Goog-Api-Key",
                                 "\\u", "\\U", "s", "k", "-", "_", "=", " ", "\\", "u", "a",
                                 "\u0131", "\u212a", "\u017f", "é", "\xb5", "\xff", "\xc0",
                                 "\x80", "\x00"]), max_size=12).map("".join))
def test_the_fast_candidate_scan_agrees_with_the_regex(text):
    from benchmark.secrets import _CANDIDATE, may_hide_a_secret

    assert may_hide_a_secret(text) == (_CANDIDATE.search(text) is not None)


def test_a_kept_set_cookie_response_header_is_refused(run):
    cassette = run / "easy" / "trial-0.json.gz"
    refs = json.loads(gzip.decompress(cassette.read_bytes()))["interactions"]
    blob = run / "interactions" / f"{refs[0]}.json.gz"
    data = json.loads(gzip.decompress(blob.read_bytes()))
    data["response"]["headers"]["Set-Cookie"] = ["a=b"]
    encoded = canonical_json(data).encode()
    sha = hashlib.sha256(encoded).hexdigest()
    (run / "interactions" / f"{sha}.json.gz").write_bytes(gzip.compress(encoded))
    blob.unlink()
    refs[0] = sha
    cassette.write_bytes(gzip.compress(json.dumps(
        {"format": "hintbench-cassette", "version": 1, "interactions": refs}).encode()))
    seal_run(run)
    with pytest.raises(VerifyError, match="header 'Set-Cookie' is not one hintbench keeps|cookie"):
        verify_run(run)


# --- 6: PNG bombs -------------------------------------------------------------------------------


def _png(width: int, height: int, rows: bytes | None = None) -> bytes:
    def chunk(kind: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)  # 8-bit greyscale
    raw = rows if rows is not None else zlib.compress(b"\0" * (width + 1) * min(height, 4))
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", raw) + chunk(b"IEND", b"")


@pytest.mark.parametrize(("width", "height"), [(13000, 13000), (1, 100000), (100000, 1)])
def test_a_png_bomb_is_refused_from_its_header(run, width, height):
    images = sorted((run / "images").glob("*.png"))
    assert images
    images[0].write_bytes(_png(width, height))
    seal_run(run)
    with pytest.raises(VerifyError, match=f"a {width}x{height} PNG; images are at most 2048"):
        verify_run(run)


def test_an_image_named_only_in_a_response_body_is_not_used(run):
    png = _png(4, 4)
    from benchmark.hints.image import pixel_digest

    digest = pixel_digest(png)
    (run / "images" / f"{digest}.png").write_bytes(png)
    _plant(run, f"see hintbench-image:{digest}")
    with pytest.raises(VerifyError, match=f"images/{digest}.png is not used by any episode"):
        verify_run(run)


def test_a_file_that_is_not_a_png_is_refused(run):
    images = sorted((run / "images").glob("*.png"))
    images[0].write_bytes(b"not a png at all")
    seal_run(run)
    with pytest.raises(VerifyError, match="not a PNG image"):
        verify_run(run)


# --- 7: a run takes only its own id ------------------------------------------------------------


@pytest.mark.parametrize("run_id", ["../../x", "baseline-oracle-collision", "Good"])
def test_a_run_id_that_is_not_the_folder_name_is_refused(run, run_id):
    doc = json.loads((run / "run.json").read_text())
    doc["recording"]["run_id"] = run_id
    (run / "run.json").write_text(json.dumps(doc, indent=2, sort_keys=True) + "\n")
    seal_run(run)
    with pytest.raises(VerifyError, match="is not the run folder's name"):
        verify_run(run)


def test_a_folder_claiming_another_runs_id_is_refused(run, tmp_path):
    evil = tmp_path / "aaa-evil"
    run.rename(evil)
    with pytest.raises(VerifyError, match="recording.run_id 'good' is not the run folder's name"):
        verify_run(evil)


# --- 8: untrusted text never reaches a terminal or a CI log raw ------------------------------


def test_a_file_name_with_a_newline_cannot_start_a_ci_command(run, capsys):
    (run / "x\n::error title=owned::y.json").write_text("{}")
    seal_run(run)
    code, out, err = run_cli(capsys, "verify", str(run))
    assert code == 1
    assert not any(line.lstrip().startswith("::") for line in (out + err).splitlines())
    assert "\\n::error" in err


def test_escape_characters_in_names_and_replies_are_shown_escaped(run, tmp_path, capsys):
    (run / "\x1b[31mred.json").write_text("{}")
    seal_run(run)
    code, out, err = run_cli(capsys, "verify", str(run))
    assert code == 1 and "\x1b" not in out + err and "\\x1b[31mred.json" in err
    _plant(run, "\x1b]0;owned\x07 \x1b[2J")
    code, out, err = run_cli(capsys, "show-cassette", str(run / "easy" / "trial-0.json.gz"))
    assert code == 0 and "\x1b" not in out and "\x07" not in out and "\\x1b]0;owned\\x07" in out


# --- 9: record enforces verify's limits while reading ------------------------------------------


def _grow(size: int):  # type: ignore[no-untyped-def]
    def hook(reply: ModelReply, ctx) -> ModelReply:  # type: ignore[no-untyped-def]
        return ModelReply(reply.text + "\n" + "x" * size, reply.usage, reply.latency_s,
                          reply.model_reported, reply.extra)

    return hook


def test_oversize_replies_end_their_episodes_and_nothing_over_the_limit_is_written(tmp_path):
    with BaselineServer(reply_hook=_grow(3_000_000)) as server:
        doc = record(tmp_path, cfg(problems=("easy",), trials=2), server.start())
    # Every reply is oversize: nothing was measured, so the run is incomplete, and no file
    # beyond the limit was written.
    assert doc["status"] == "incomplete"
    folder = tmp_path / "cassettes" / "r"
    assert all(p.stat().st_size < MAX_BODY_BYTES for p in folder.rglob("*") if p.is_file())
    transcript = json.loads((tmp_path / "runs" / "r" / "episodes" / "easy" / "trial-0.json")
                            .read_text())
    assert "the limit on one reply is 2,000,000" in transcript["error"]


def test_an_oversize_reply_in_one_episode_replays_as_the_same_error(tmp_path):
    calls = {"n": 0}

    def first_huge(reply: ModelReply, ctx) -> ModelReply:  # type: ignore[no-untyped-def]
        calls["n"] += 1
        return _grow(3_000_000)(reply, ctx) if calls["n"] == 1 else reply

    with BaselineServer(reply_hook=first_huge) as server:
        doc = record(tmp_path, cfg(problems=("easy", "wall")), server.start())
    assert [e["outcome"] for e in doc["episodes"]][0] == "error"
    folder = tmp_path / "cassettes" / "r"
    [stored] = cassette_interactions(folder / "easy" / "trial-0.json.gz")
    assert stored["response"]["headers"]["x-hintbench-synthetic"] == ["oversize"]
    assert replay_run(folder, out=None)["episodes"] == doc["episodes"]
    verify_run(folder)


@pytest.mark.skipif(not Path("/proc/self/clear_refs").exists(), reason="reads /proc (Linux)")
def test_a_huge_reply_never_fills_the_recorders_memory(tmp_path):
    """A 100 MB reply: the recorder (a process of its own; the server is this one) stops
    reading at 2 MB, so its peak memory stays near what importing the SDK costs."""
    big = "x" * 100_000_000

    def hook(reply: ModelReply, ctx) -> ModelReply:  # type: ignore[no-untyped-def]
        return ModelReply(reply.text + big, reply.usage, reply.latency_s, reply.model_reported,
                          reply.extra)

    # ru_maxrss would count the test process's own memory (Linux carries the peak across the
    # fork and exec), so the child resets its high-water mark and reads VmHWM itself.
    code = f"""
import sys
sys.path.insert(0, {str(ROOT)!r})
from pathlib import Path
with open("/proc/self/clear_refs", "w") as fh:
    fh.write("5")
from benchmark.recording.record import record_run
from benchmark.runs.config import RunConfig
doc = record_run(RunConfig(model="openai:baseline-greedy", problems=("easy",), trials=1,
                 max_feedback=0), run_id="big", base_url=sys.argv[1],
                 cassettes=Path({str(tmp_path)!r}) / "c", out=Path({str(tmp_path)!r}) / "o")
peak_kb = next(int(line.split()[1]) for line in open("/proc/self/status")
               if line.startswith("VmHWM:"))
print(doc["episodes"][0]["outcome"], peak_kb // 1024)
"""
    with BaselineServer(reply_hook=hook) as server:
        done = subprocess.run([sys.executable, "-c", code, server.start()], capture_output=True,
                              text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    outcome, peak_mb = done.stdout.split()
    assert outcome == "error"
    assert int(peak_mb) < 200, f"the recorder peaked at {peak_mb} MB for a 100 MB reply"


# --- 10: keys never travel or land where they should not ----------------------------------------


def _echo_authorization(reply: ModelReply, ctx) -> ModelReply:  # type: ignore[no-untyped-def]
    return ModelReply(reply.text + "\nyou sent: " + ctx.headers.get("authorization", "none"),
                      reply.usage, reply.latency_s, reply.model_reported, reply.extra)


def test_a_base_url_gets_the_dummy_key_even_when_a_real_key_is_set(tmp_path, monkeypatch):
    monkeypatch.setenv("OPENAI_API_KEY", "sk-proj-" + "Real" * 10)
    with BaselineServer(reply_hook=_echo_authorization) as server:
        record(tmp_path, cfg(problems=("easy",)), server.start())
    transcript = (tmp_path / "runs" / "r" / "episodes" / "easy" / "trial-0.json").read_text()
    assert f"you sent: Bearer {DUMMY_KEY}" in transcript and "Real" not in transcript
    verify_run(tmp_path / "cassettes" / "r")  # the echoed dummy key is no secret


def test_a_key_named_by_api_key_env_is_sent_and_redacted_everywhere(tmp_path, monkeypatch):
    secret = "sk-proj-" + "Named" * 8
    monkeypatch.setenv("MY_SERVER_KEY", secret)
    with BaselineServer(reply_hook=_echo_authorization) as server:
        doc = record(tmp_path, cfg(problems=("easy",)), server.start(), key_env="MY_SERVER_KEY")
    assert doc["status"] == "complete"
    written = [p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()]
    written = [gzip.decompress(b) if b[:2] == b"\x1f\x8b" else b for b in written]
    assert not any(secret.encode() in b for b in written)  # cassettes and transcripts alike
    transcript = (tmp_path / "runs" / "r" / "episodes" / "easy" / "trial-0.json").read_text()
    assert "you sent: Bearer REDACTED" in transcript
    monkeypatch.delenv("MY_SERVER_KEY")
    assert replay_run(tmp_path / "cassettes" / "r", out=None)["episodes"] == doc["episodes"]


def test_an_unset_api_key_env_is_named(tmp_path):
    with pytest.raises(BadInputError, match="--api-key-env NO_SUCH_VAR: that variable is not set"):
        record(tmp_path, cfg(problems=("easy",)), "http://127.0.0.1:9/v1", key_env="NO_SUCH_VAR")
    assert not (tmp_path / "cassettes").exists()


# --- 12: messages that say what differs --------------------------------------------------------


def _edit(run: Path, edit) -> None:  # type: ignore[no-untyped-def]
    doc = json.loads((run / "run.json").read_text())
    edit(doc)
    (run / "run.json").write_text(json.dumps(doc, indent=2, sort_keys=True) + "\n")
    seal_run(run)


def test_a_changed_token_count_is_named(run):
    _edit(run, lambda d: d["episodes"][0].update(tokens={"prompt": 1, "completion": 1}))
    with pytest.raises(VerifyError, match="tokens differs \\(replayed .*, recorded "):
        verify_run(run)


def test_a_changed_base_url_is_a_request_mismatch_not_image_drift(run):
    _edit(run, lambda d: d["recording"].update(base_url="http://127.0.0.1:1/v2"))
    with pytest.raises(VerifyError) as exc:
        verify_run(run)
    assert "image drift" not in str(exc.value) and "posts to http://127.0.0.1:1/v2" in str(exc.value)


def test_a_renamed_episode_is_named(run):
    def rename(d):  # type: ignore[no-untyped-def]
        d["episodes"][0]["problem"] = "wall"

    _edit(run, rename)
    with pytest.raises(VerifyError, match="lists episode 'wall' trial 0, which the configuration "
                       "does not make; it lacks episode 'easy' trial 0"):
        verify_run(run)


def test_a_version_that_is_not_a_version_is_never_echoed_into_a_pip_line(run):
    _edit(run, lambda d: d["manifest"]["packages"].update(openai="1.0; touch /tmp/owned"))
    with pytest.raises(VerifyError, match="manifest.packages.openai is not a version") as exc:
        verify_run(run)
    assert "pip install openai==1.0; touch" not in str(exc.value)


# --- 13: check --paths-file and the z3 engine are bounded --------------------------------------


def test_an_overlong_batch_line_gets_an_error_line_and_the_batch_goes_on(tmp_path, capsys):
    f = tmp_path / "paths.jsonl"
    good = '{"problem": "easy", "path": [[0.5, 0.5]]}\n'
    f.write_text(good + '{"problem": "easy", "path": [' + "[0.5, 0.5], " * 200_000 + "]}\n" + good)
    code, out, _ = run_cli(capsys, "check", "--paths-file", str(f), "--json")
    lines = [json.loads(x) for x in out.splitlines()]
    assert code == 0 and len(lines) == 3
    assert "at most 1,000,000 are read" in lines[1]["error"] and lines[1]["line"] == 2
    assert "valid" in lines[0] and "valid" in lines[2]


def test_a_number_error_in_a_batch_line_names_its_problem(tmp_path, capsys):
    f = tmp_path / "paths.jsonl"
    f.write_text('{"problem": "maze", "path": [[' + "9" * 5000 + ", 1]]}\n")
    code, out, _ = run_cli(capsys, "check", "--paths-file", str(f), "--json")
    [line] = [json.loads(x) for x in out.splitlines()]
    assert line["problem"] == "maze" and "(5000 characters)" in line["error"]
    assert "set_int_max_str_digits" not in line["error"]


def test_the_z3_engine_refuses_a_path_beyond_its_pair_cap_at_once(capsys):
    path = json.dumps([[i % 7, i % 5] for i in range(10_000)])
    code, _, err = run_cli(capsys, "check", "maze", "--path", path, "--engine", "z3")
    assert code == 2 and "the z3 engine checks at most 20,000 segment-obstacle pairs" in err
    code, out, _ = run_cli(capsys, "check", "maze", "--path", path)  # the exact engine takes it
    assert code == 0 and "INVALID" in out


def test_the_limit_table_in_the_docs_is_the_one_the_code_enforces():
    from benchmark.limits import limits_table

    docs = (ROOT / "docs" / "record-replay.md").read_text(encoding="utf-8")
    assert limits_table() in docs


def test_the_surrogate_helper_keeps_valid_text():
    from benchmark.text import valid_unicode

    assert valid_unicode("a\ud800b\U0001f600") == "a\ufffdb\U0001f600"
    assert json.loads('"\\ud83d\\ude00"') == "\U0001f600" == valid_unicode(json.loads('"\\ud83d\\ude00"'))



def _escaped_char(char: str) -> str:
    named = {"\n": "\\n", "\t": "\\t", "\r": "\\r"}
    if char in named:
        return named[char]
    return f"\\x{ord(char):02x}" if ord(char) < 0x100 else f"\\u{ord(char):04x}"


def _unsafe(char: str) -> bool:
    code = ord(char)
    return (code <= 0x1F or 0x7F <= code <= 0x9F or code in (0x2028, 0x2029, 0xFEFF)
            or 0x202A <= code <= 0x202E or 0x2066 <= code <= 0x2069 or 0xD800 <= code <= 0xDFFF)


@pytest.mark.parametrize(("text", "one_line", "multiline"), [
    ("plain text, ünïcode", "plain text, ünïcode", "plain text, ünïcode"),
    ("a\nb\tc", "a\\nb\\tc", "a\nb\tc"),
    ("\x1b[31m::error", "\\x1b[31m::error", "\\x1b[31m::error"),
    ("cr\r\n", "cr\\r\\n", "cr\\r\n"),
    ("\u2028\u202e\ufeff\ud800", "\\u2028\\u202e\\ufeff\\ud800", "\\u2028\\u202e\\ufeff\\ud800"),
    ("", "", ""),
])
def test_safe_text_known_answers(text, one_line, multiline):
    from benchmark.text import safe_text

    assert safe_text(text) == one_line
    assert safe_text(text, multiline=True) == multiline


@settings(max_examples=300, deadline=None)
@given(st.text(alphabet=st.characters(codec=None, exclude_categories=()), max_size=40)
       | st.lists(st.sampled_from(["\n", "\t", "\r", "\x00", "\x1b", "\x7f", "\x9f", "\xa0",
                                   "\u2028", "\u202a", "\u2066", "\ufeff", "\ud800", "a", " ",
                                   "é", "\u200b", "\U0001f600"]), max_size=20).map("".join))
def test_safe_text_escapes_exactly_the_unsafe_characters(text):
    """The fast paths (printable text returned as it is; one pass for several lines) give what
    escaping character by character gives."""
    from benchmark.text import safe_text

    def by_hand(keep: str) -> str:
        return "".join(c if c in keep or not _unsafe(c) else _escaped_char(c) for c in text)

    assert safe_text(text) == by_hand("")
    assert safe_text(text, multiline=True) == by_hand("\n\t")


def test_redaction_follows_the_environment_as_it_changes(monkeypatch):
    from benchmark.secrets import redact_secrets, register_secret

    key = "sk-test-" + "k" * 30
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    assert redact_secrets(f"echo {key}") == f"echo {key}"
    monkeypatch.setenv("OPENAI_API_KEY", key)
    assert redact_secrets(f"echo {key}") == "echo REDACTED"
    monkeypatch.delenv("OPENAI_API_KEY")
    assert redact_secrets(f"echo {key}") == f"echo {key}"
    other = "registered-" + "r" * 20
    assert redact_secrets(other) == other
    register_secret(other)
    assert redact_secrets(other) == "REDACTED"


def test_an_empty_key_variable_redacts_nothing_and_escaped_keys_follow_the_environment(
        monkeypatch):
    from benchmark.secrets import redact_json_text, redact_secrets

    key = "sk-test-" + "e" * 30
    escaped = json.dumps({"echo": "\\u0073" + key[1:]}).replace("\\\\", "\\")
    for var in ("OPENAI_API_KEY", "ANTHROPIC_API_KEY", "GEMINI_API_KEY", "GOOGLE_API_KEY"):
        monkeypatch.setenv(var, "")  # set, but empty: no value to redact
    assert redact_secrets("plain text") == "plain text"
    assert redact_json_text(escaped) == escaped
    monkeypatch.setenv("GEMINI_API_KEY", key)
    assert key not in json.loads(redact_json_text(escaped))["echo"]
    assert json.loads(redact_json_text(escaped)) == {"echo": "REDACTED"}
    monkeypatch.setenv("GEMINI_API_KEY", "")
    assert redact_json_text(escaped) == escaped


def _member(data: bytes) -> bytes:
    return gzip.compress(data, mtime=0)


@pytest.mark.parametrize("packed", [
    _member(b'{"a": 1}'),  # the usual case: one member
    _member(b"x" * 5000) + _member(b"y" * 10),  # two members: GzipFile reads both
    _member(b"hello")[:-3],  # truncated: no complete trailer
    _member(b"hello")[:-8] + b"\0" * 8,  # a wrong CRC and length
    _member(b"hello") + b"trailing bytes",  # garbage after the member
    b"not gzip at all",
    b"",
    _member(b"z" * 3000),  # over the limit below once inflated
], ids=["one", "two-members", "truncated", "bad-crc", "trailing", "not-gzip", "empty", "bomb"])
def test_reading_a_gzip_file_in_one_call_answers_as_the_streaming_reader(packed, tmp_path):
    """read_gz inflates a small file in one call; whatever the bytes, it returns what GzipFile
    returns, or refuses what it refuses (both as a CassetteError)."""
    from benchmark.cassettes import CassetteError, _read_gz_streaming, read_gz

    path = tmp_path / "blob.json.gz"
    path.write_bytes(packed)
    limit = 2_000 if packed == _member(b"z" * 3000) else 100_000

    def outcome(reader):  # type: ignore[no-untyped-def]
        try:
            return ("data", reader(path, limit))
        except CassetteError as exc:
            return ("refused", "larger than" in str(exc))

    assert outcome(read_gz) == outcome(_read_gz_streaming)


# --- a document nested too deeply gets one error line naming its file -------------------------

DEEP = "[" * 200_000 + "]" * 200_000


def _plant_deep(folder: Path, where: str) -> str:
    """Replace one of the run's JSON documents by DEEP and reseal; returns the file's name."""
    cassette = folder / "easy" / "trial-0.json.gz"
    if where == "run.json":
        (folder / "run.json").write_text(DEEP)
        name = "run.json"
    elif where == "trial":
        cassette.write_bytes(gzip.compress(DEEP.encode()))
        name = "trial-0.json.gz"
    else:  # an interaction blob: one the first episode's cassette lists
        refs = json.loads(gzip.decompress(cassette.read_bytes()))["interactions"]
        blob = folder / "interactions" / f"{refs[0]}.json.gz"
        blob.write_bytes(gzip.compress(DEEP.encode()))
        name = blob.name
    seal_run(folder)
    return name


def _one_error_line(code: int, err: str, name: str) -> None:
    assert code != 0
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err[-2000:]
    assert name in lines[0]


@pytest.fixture(scope="module")
def recorded_text(tmp_path_factory) -> Path:
    """A run without image hints: every exchange can be replaced without orphaning an image."""
    tmp = tmp_path_factory.mktemp("hostile-text")
    with BaselineServer() as server:
        record(tmp, cfg(problems=("easy",)), server.start(), run_id="good")
    return tmp / "cassettes" / "good"


@pytest.fixture
def text_run(recorded_text, tmp_path) -> Path:
    return unverified_copy(recorded_text, tmp_path)


@pytest.mark.parametrize("where", ["run.json", "trial", "interaction"])
@pytest.mark.parametrize("command", ["verify", "replay", "site"])
def test_a_deeply_nested_document_gets_one_error_line_naming_the_file(text_run, tmp_path, capsys,
                                                                       where, command):
    run = text_run
    name = _plant_deep(run, where)
    args = {"verify": ["verify", str(run)],
            "replay": ["replay", str(run), "--out", str(tmp_path / "replayed"), "--quiet"],
            "site": ["site", "build", "--runs", str(run), "--out", str(tmp_path / "_site"),
                     "--quiet"]}[command]
    code, _, err = run_cli(capsys, *args)
    _one_error_line(code, err, name)


@pytest.mark.parametrize("where", ["run.json", "trial", "interaction"])
def test_check_submission_names_the_deeply_nested_file(text_run, tmp_path, capsys, where):
    import shutil as sh

    run = text_run
    repo = tmp_path / "repo"
    (repo / "cassettes").mkdir(parents=True)
    (repo / "README.md").write_text("base\n")

    def git(*args: str) -> None:
        subprocess.run(["git", "-C", str(repo), *args], check=True, capture_output=True)

    git("init", "-q", "-b", "main")
    git("config", "user.email", "t@example.invalid")
    git("config", "user.name", "t")
    git("add", "-A")
    git("commit", "-q", "-m", "base")
    git("checkout", "-q", "-b", "submission")
    folder = repo / "cassettes" / "good"
    sh.copytree(run, folder)
    name = _plant_deep(folder, where)
    git("add", "-A")
    git("commit", "-q", "-m", "submission")
    code, _, err = run_cli(capsys, "check-submission", "--base", "main", "--repo", str(repo))
    _one_error_line(code, err, name)
