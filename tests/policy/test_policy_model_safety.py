"""Loading a model zip never unpickles what the file holds.

SB3 keeps cloudpickled objects in a zip's ``data`` entry; ``agents.ppo.load_ppo`` (used by
``load_model``, hence eval/render/the policy node, and by training's resume) rebuilds each
of them itself. Crafted zips whose pickles would create a marker file must either fail with a
PolicyError naming the file, or load safely, and the marker must never appear.
"""

import base64
import contextlib
import io
import json
import os
import pickle
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch
from stable_baselines3 import PPO

from sango_policy.agents.ppo import load_model, load_ppo, model_observation_config
from sango_policy.errors import PolicyError
from sango_policy.observation import observation_space

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = sorted(
    [
        *(ROOT / "sango_policy/sango_policy/models").glob("*.zip"),
        *(ROOT / "docs/results/paper").glob("*.zip"),
        *(ROOT / "docs/results/moves").glob("*.zip"),
    ]
)
SOURCE = ROOT / "sango_policy/sango_policy/models/mosang-eval-grouping.zip"
SANGO = Path(sys.executable).parent / "sango"


class _Touch:
    """Unpickling this creates (truncates) ``path``: what a hostile pickle could do."""

    def __init__(self, path: Path) -> None:
        self.path = str(path)

    def __reduce__(self) -> tuple[object, tuple[str, str]]:
        return (open, (self.path, "w"))


def _payload(marker: Path) -> str:
    return base64.b64encode(pickle.dumps(_Touch(marker))).decode()


def _entries(src: Path) -> dict[str, bytes]:
    with zipfile.ZipFile(src) as z:
        return {n: z.read(n) for n in z.namelist()}


def _write(dst: Path, entries: dict[str, bytes]) -> Path:
    with zipfile.ZipFile(dst, "w") as z:
        for n, b in entries.items():
            z.writestr(n, b)
    return dst


def _craft(dst: Path, key: str, marker: Path, src: Path = SOURCE) -> Path:
    """``src`` with the ``data`` entry ``key`` carrying a pickle that creates ``marker``
    (the other fields SB3 writes next to it are kept, so only the pickle is hostile)."""
    entries = _entries(src)
    data = json.loads(entries["data"])
    entry = data.get(key) if isinstance(data.get(key), dict) else {":type:": "<class 'object'>"}
    data[key] = {**entry, ":serialized:": _payload(marker)}
    entries["data"] = json.dumps(data).encode()
    return _write(dst, entries)


def _expected(path: Path) -> object:
    grouping = "'groups'" in json.loads(_entries(path)["data"])["observation_space"]["spaces"]
    return observation_space(model_observation_config(path), grouping)


def test_the_payload_is_live(tmp_path) -> None:
    """Control: the crafted pickle does create the marker when something unpickles it, and
    plain ``PPO.load`` of a crafted zip does unpickle it (what load_ppo must avoid)."""
    marker = tmp_path / "control"
    pickle.loads(base64.b64decode(_payload(marker)))
    assert marker.exists()
    marker.unlink()
    evil = _craft(tmp_path / "evil.zip", "lr_schedule", marker)
    with contextlib.suppress(Exception):  # a file object is no schedule: too late by then
        PPO.load(evil, device="cpu")
    assert marker.exists()


@pytest.mark.parametrize(
    "key",
    ["policy_class", "rollout_buffer_class", "lr_schedule", "clip_range", "observation_space",
     "action_space", "_last_obs", "ep_info_buffer", "not_an_sb3_entry"],
)  # fmt: skip
def test_crafted_entries_never_run(tmp_path, key) -> None:
    marker = tmp_path / "pwned"
    evil = _craft(tmp_path / "evil.zip", key, marker)
    try:
        model = load_model(evil, _expected(SOURCE))
    except PolicyError as exc:
        assert "evil.zip" in str(exc) and key in str(exc)
        assert "\n" not in str(exc)
    else:  # loaded safely: the payload was replaced by a rebuilt entry
        assert key not in ("policy_class", "rollout_buffer_class", "not_an_sb3_entry")
        obs = {k: np.zeros(sp.shape, np.float32) for k, sp in _expected(SOURCE).spaces.items()}
        assert 0 <= int(model.predict(obs, deterministic=True)[0]) < 9
    assert not marker.exists()


def test_class_entries_must_be_known_classes(tmp_path) -> None:
    """A bare reference to another importable global (here ``os.system``) is refused."""
    import os

    entries = _entries(SOURCE)
    data = json.loads(entries["data"])
    data["policy_class"][":serialized:"] = base64.b64encode(pickle.dumps(os.system)).decode()
    entries["data"] = json.dumps(data).encode()
    with pytest.raises(PolicyError, match=r"other\.zip.*'policy_class'.*known classes"):
        load_ppo(_write(tmp_path / "other.zip", entries))


def test_unrebuildable_schedules_are_refused(tmp_path) -> None:
    entries = _entries(SOURCE)
    data = json.loads(entries["data"])
    data["clip_range"]["value_schedule"] = "LinearSchedule(start=0.2, end=0.0)"
    entries["data"] = json.dumps(data).encode()
    with pytest.raises(PolicyError, match=r"sched\.zip.*'clip_range'.*constant"):
        load_ppo(_write(tmp_path / "sched.zip", entries))


def test_a_hostile_tensor_file_is_refused(tmp_path) -> None:
    """The ``*.pth`` entries are torch pickles; SB3 loads them with weights_only=True."""
    marker = tmp_path / "pwned"
    entries = _entries(SOURCE)
    buf = io.BytesIO()
    torch.save(_Touch(marker), buf)
    entries["policy.pth"] = buf.getvalue()
    with pytest.raises(PolicyError, match=r"tensors\.zip.*weights_only.*io\.open") as err:
        load_ppo(_write(tmp_path / "tensors.zip", entries))
    assert "\n" not in str(err.value)
    assert not marker.exists()


class _System:
    """Pickles as a call of os.system (module posix, which torch blocks by name)."""

    def __reduce__(self) -> tuple[object, tuple[str]]:
        return os.system, ("true",)


@pytest.mark.parametrize(
    ("payload", "reason"),
    [(_System(), "posix.system"), (b"\x80\x02garbage", "Unsupported operand")],
    ids=["blocked-module", "garbage"],
)
def test_a_refused_tensor_file_says_why_not_how_to_unblock_it(tmp_path, payload, reason) -> None:
    """torch words its refusals differently by cause (and version); the one line says the
    reason, never torch's advice to load without weights_only."""
    entries = _entries(SOURCE)
    if isinstance(payload, bytes):
        entries["pytorch_variables.pth"] = payload
    else:
        buf = io.BytesIO()
        torch.save(payload, buf)
        entries["pytorch_variables.pth"] = buf.getvalue()
    with pytest.raises(PolicyError) as err:
        load_ppo(_write(tmp_path / "refused.zip", entries))
    text = str(err.value)
    assert "\n" not in text and reason in text.split("refused by weights_only loading: ")[1]
    assert "False" not in text, text


@pytest.mark.parametrize("arch", [[100_000, 100_000], "foo", {"pi": [64] * 40}, [True]])
def test_a_network_too_big_to_build_is_refused_before_it_is_built(tmp_path, arch) -> None:
    """SB3 builds the policy from ``policy_kwargs`` before it reads the weights: a few bytes
    of JSON asking for 10**10 parameters would take the machine's memory."""
    entries = _entries(SOURCE)
    data = json.loads(entries["data"])
    data["policy_kwargs"] = {"net_arch": arch}
    entries["data"] = json.dumps(data).encode()
    with pytest.raises(PolicyError, match=r"arch\.zip: policy_kwargs\.net_arch .* not a network"):
        load_ppo(_write(tmp_path / "arch.zip", entries))


def test_a_zip_declaring_more_than_a_model_holds_is_refused(tmp_path, monkeypatch) -> None:
    import sango_policy.agents.ppo as ppo

    monkeypatch.setattr(ppo, "MAX_MODEL_BYTES", 100_000)  # the source holds about 1 MB
    with pytest.raises(PolicyError, match=r"bytes uncompressed, over the 100,000"):
        load_ppo(SOURCE)


def test_tensors_load_weights_only(monkeypatch) -> None:
    calls: list[dict[str, object]] = []
    real = torch.load

    def spy(*args: object, **kwargs: object) -> object:
        calls.append(kwargs)
        return real(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(torch, "load", spy)
    load_ppo(SOURCE)
    assert len(calls) == 3  # policy, policy.optimizer, pytorch_variables
    assert all(c.get("weights_only") is True for c in calls)


@pytest.mark.parametrize("key", ["policy_class", "observation_space"])
def test_cli_eval_of_a_crafted_zip(tmp_path, key) -> None:
    marker = tmp_path / "pwned"
    evil = _craft(tmp_path / "evil.zip", key, marker)
    r = subprocess.run(
        [str(SANGO), "eval", "--scenario", "env-1", "--episodes", "1", "--policy", str(evil)],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    if r.returncode == 2:
        errors = [line for line in r.stderr.splitlines() if line.startswith("error:")]
        assert len(errors) == 1 and "evil.zip" in errors[0], r.stderr
    else:
        assert r.returncode == 0, r.stderr
    if key == "policy_class":
        assert r.returncode == 2
    assert not marker.exists()


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_shipped_models_load_and_act_as_before(path) -> None:
    """The safe loader gives the same network and the same greedy actions as SB3's own
    (unpickling) loader of the same trusted file."""
    expected = _expected(path)
    safe = load_model(path, expected)
    trusted = PPO.load(path, device="cpu")
    assert safe.observation_space == trusted.observation_space
    assert safe.action_space == trusted.action_space
    ours, theirs = safe.policy.state_dict(), trusted.policy.state_dict()
    assert ours.keys() == theirs.keys()
    assert all(torch.equal(ours[k], theirs[k]) for k in theirs)
    rng = np.random.default_rng(0)
    for _ in range(5):
        obs = {k: rng.uniform(sp.low, sp.high).astype(np.float32)
               for k, sp in expected.spaces.items()}  # fmt: skip
        a_safe, _ = safe.predict(obs, deterministic=True)
        a_trusted, _ = trusted.predict(obs, deterministic=True)
        assert int(a_safe) == int(a_trusted)
    assert safe.clip_range(1.0) == trusted.clip_range(1.0)
    assert safe.lr_schedule(1.0) == trusted.lr_schedule(1.0)
