"""The body cache: each character's body built once, off the server's interpreter (in the
planning process), waited for when asked before it is ready; a failed build is that
body's error alone."""

from __future__ import annotations

import logging
import os
import threading
from concurrent.futures import Future, ThreadPoolExecutor

import pytest

from sparring.server import config
from sparring.server.behaviour.planning import PlanningWorker
from sparring.server.motion import characters
from sparring.server.output import bodies
from tests.output.test_gltf import read_glb

CHARACTERS = characters.library()


def _pid_of_build(c: characters.Character, lod: int) -> tuple[bytes, float]:
    return str(os.getpid()).encode(), 0.0


def test_bodies_are_built_in_the_planning_process() -> None:
    worker = PlanningWorker(config.load(None, {"record_dir": ""}, environ={}))
    try:
        kid = CHARACTERS["kid"]
        pid = int(worker.call(_pid_of_build, kid, 0).result(timeout=120)[0])
        data, took_s = worker.call(bodies.body_glb, kid, 0).result(timeout=120)
    finally:
        worker.shutdown()
    assert pid != os.getpid()  # not a thread of ours: the tick keeps the interpreter
    doc, _ = read_glb(data)
    assert doc["skins"][0]["joints"] and 0.0 < took_s < 60.0


def test_each_body_is_built_once_and_a_request_waits_for_it() -> None:
    calls: list[str] = []
    gate = threading.Event()
    pool = ThreadPoolExecutor(max_workers=1)

    def submit(fn: bodies.Build, c: characters.Character, lod: int) -> Future[bodies.Built]:
        calls.append(f"{c.name} {lod}")
        return pool.submit(lambda: (gate.wait(10), (f"{c.name} {lod}".encode(), 0.0))[1])

    cache = bodies.BodyCache(submit)
    cache.warm(CHARACTERS[n] for n in ("kid", "giant"))
    assert not cache.ready()
    got: list[bytes] = []
    asker = threading.Thread(target=lambda: got.append(cache.glb(CHARACTERS["kid"])))
    asker.start()
    asker.join(0.2)
    assert asker.is_alive() and not got  # waiting for the build, not starting another
    gate.set()
    asker.join(10)
    assert got == [b"kid 0"] and cache.glb(CHARACTERS["giant"], 1) == b"giant 1"
    # every level of detail of every character, the finest first, each built once
    assert cache.ready() and calls == ["kid 0", "giant 0", "kid 1", "giant 1"]
    pool.shutdown()


def test_a_failed_build_is_that_bodys_error_only(caplog: pytest.LogCaptureFixture) -> None:
    def submit(fn: bodies.Build, c: characters.Character, lod: int) -> Future[bodies.Built]:
        if c.name == "kid":
            raise_in: Future[bodies.Built] = Future()
            raise_in.set_exception(ValueError("no surface"))
            return raise_in
        return bodies._here(lambda c, lod: (b"ok", 0.0), c, lod)

    cache = bodies.BodyCache(submit)
    with caplog.at_level(logging.ERROR, logger=bodies.__name__):
        cache.warm(CHARACTERS[n] for n in ("kid", "giant"))
    assert cache.ready() and cache.glb(CHARACTERS["giant"]) == b"ok"
    with pytest.raises(ValueError, match="no surface"):
        cache.glb(CHARACTERS["kid"])
    assert [r.getMessage() for r in caplog.records] == [
        f"could not build the body of kid (lod {lod}): no surface" for lod in bodies.LODS
    ]
