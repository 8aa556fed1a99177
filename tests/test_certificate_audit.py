"""The adversarial audit in small: drawn grazing, near-contact and thin-plate motions on the Panda.

Each drawn motion (`scripts/audit_certificates.py` builds it) is certified by the sphere
hierarchy and by coal with the default rule, and compared with the dense exact check
(2e-4 rad per joint): no motion is certified where it collides over more than the
certificate's tolerance of pair motion, and every collision a certificate reports is one
(coal and python-fcl both find the state colliding). Work is bounded by the examples
drawn and the motions' lengths (at most 2,500 dense states each), never by time.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from planner.collision import CertificateRule
from planner.io.scene import load_scene
from tests.conftest import ROOT, SCENES

STEP = 2e-4  # [rad] per joint, the dense check
EXAMPLES = 30


def _audit():
    path = os.path.join(ROOT, "scripts", "audit_certificates.py")
    spec = importlib.util.spec_from_file_location("audit_certificates", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


audit = _audit()


@pytest.fixture(scope="module")
def scenes():
    spec = load_scene(os.path.join(SCENES, "panda_shelf.yaml"))
    rng = np.random.default_rng(0)
    shelf = audit.Scene("panda_shelf", spec.robot, spec.world, rng)
    world, seeds = audit.plate_world(spec.robot, spec.world, rng, 3)
    plates = audit.Scene("plates", spec.robot, world, rng)
    return shelf, plates, seeds


def _check(scene, motion) -> None:
    rule = CertificateRule()
    truth = audit.dense_truth(scene, motion, STEP, full=True)
    for checker in (scene.hierarchy, scene.coal):
        v = checker.certify_motion(motion.qa, motion.qb, rule)
        if v.certified:
            assert not truth.collides or truth.stretch_motion <= rule.tolerance, (
                f"{type(checker).__name__} certified a {motion.kind} motion colliding over "
                f"{truth.stretch_motion:.3g} m of pair motion ({truth.pair})"
            )
        elif v.collides:
            assert not scene.coal.is_valid(v.state) and not scene.fcl.is_valid(v.state)


@settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow],
)
@given(seed=st.integers(0, 2**32 - 1), kind=st.sampled_from(["graze", "near", "plate"]))
def test_no_certificate_passes_a_colliding_motion(scenes, seed, kind):
    shelf, plates, seeds = scenes
    if kind == "plate":
        plates.rng = np.random.default_rng(seed)
        q, h = seeds[seed % len(seeds)]
        motion, scene = audit.plate_motion(plates, q, h), plates
    else:
        shelf.rng = np.random.default_rng(seed)
        motion, scene = audit.contact_motions(shelf, kind), shelf
    assume(motion is not None)
    _check(scene, motion)


def test_the_audit_builds_each_kind_as_intended(scenes):
    """Grazing and plate motions collide on the dense check; near-contact ones pass close."""
    shelf, plates, seeds = scenes
    shelf.rng = plates.rng = np.random.default_rng(1)
    made = {"graze": [], "near": [], "plate": []}
    for _ in range(200):
        for kind in ("graze", "near"):
            if len(made[kind]) < 4 and (m := audit.contact_motions(shelf, kind)) is not None:
                made[kind].append(audit.dense_truth(shelf, m, STEP, full=False).collides)
        q, h = seeds[len(made["plate"]) % len(seeds)]
        if len(made["plate"]) < 4 and (m := audit.plate_motion(plates, q, h)) is not None:
            made["plate"].append(audit.dense_truth(plates, m, STEP, full=False).collides)
        if all(len(v) == 4 for v in made.values()):
            break
    assert all(len(v) == 4 for v in made.values()), made
    assert all(made["graze"]) and all(made["plate"])
    assert not all(made["near"])


def test_the_audit_catches_a_loose_certificate(scenes):
    """A rule accepting 10 cm of unchecked pair motion passes grazing motions that collide."""
    shelf = scenes[0]
    loose = CertificateRule(tolerance=0.1, handoff=0.2)
    caught = 0
    for seed in range(40):
        shelf.rng = np.random.default_rng(seed)
        m = audit.contact_motions(shelf, "graze")
        if m is None:
            continue
        truth = audit.dense_truth(shelf, m, STEP, full=True)
        v = shelf.hierarchy.certify_motion(m.qa, m.qb, loose)
        caught += v.certified and truth.stretch_motion > CertificateRule().tolerance
    assert caught > 0


def test_the_script_prints_its_table_and_writes_json(tmp_path):
    out = tmp_path / "a.json"
    cmd = [sys.executable, os.path.join(ROOT, "scripts", "audit_certificates.py"), "--n", "10"]
    cmd += ["--robots", "panda", "--panda", str(tmp_path / "absent"), "--json", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=900, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "certified but colliding beyond the tolerance: 0" in done.stdout
    report = json.loads(out.read_text())
    (row,) = report["robots"]
    assert row["robot"] == "panda" and set(row["checkers"]) == {"hierarchy", "coal"}
    for tally in row["checkers"].values():
        assert tally["motions"] >= 8 and tally["certified_but_collides_beyond_tolerance"] == 0
        assert sum(k[0] for k in tally["by_kind"].values()) == tally["motions"]
