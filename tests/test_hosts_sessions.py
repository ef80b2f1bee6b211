"""Sessions: a job's state kept per document between runs (the segment job's Propagator)."""

import os

import cv2
import numpy as np
import pytest

import patina
from patina.hosts import Request
from patina.hosts.run import MAX_SESSIONS, clear_sessions, from_array, run_job, session, to_array
from patina.samples import load_sample


@pytest.fixture(scope="module")
def scene():
    image = load_sample("lighthouse")[::12, ::12][:32, :40].astype(np.float32)
    strokes = np.zeros((32, 40, 4), np.float32)
    strokes[2:5, 2:14] = (0.9, 0.1, 0.1, 1)
    strokes[24:28, 22:36] = (0.1, 0.2, 0.9, 1)
    more = strokes.copy()
    more[12:20, 30:33] = (0.1, 0.8, 0.2, 1)   # one added stroke, a new colour
    return image, strokes, more


def segment(image, strokes, document, method="ip", seed=0):
    cv2.setRNGSeed(0)  # GrabCut draws from OpenCV's global RNG (see test_hosts_bridge)
    request = Request("segment", {"method": method, "seed": seed},
                      {"image": from_array(image), "scribbles": from_array(strokes)},
                      document=document)
    return to_array(run_job(request).layers[0][1])


def labels(regions, colors):
    """Each pixel's stroke colour index from a regions layer."""
    distance = np.abs(regions[:, :, None, :3] - np.asarray(colors)[None, None]).sum(axis=3)
    return np.argmin(distance, axis=2)


def test_segment_session_updates_and_matches_a_fresh_fit(scene):
    image, strokes, more = scene
    clear_sessions()
    first = segment(image, strokes, "doc")
    state = session("doc", "segment")
    propagator = state["propagator"]
    assert propagator.scribbles.n_labels == 2
    # the same strokes again: the kept segmentation, no new learning
    again = segment(image, strokes, "doc")
    np.testing.assert_array_equal(again, first)
    # one added stroke: the same Propagator goes on (update), close to a fresh fit
    updated = segment(image, more, "doc")
    assert session("doc", "segment")["propagator"] is propagator
    assert propagator.scribbles.n_labels == 3
    cv2.setRNGSeed(0)
    fresh = patina.segment(image, more, method="ip", seed=0)
    colors = fresh.colors
    # the propagation tests' update tolerance: >= 95 % of the labels as a fresh fit
    assert np.mean(labels(updated, colors) == fresh.labels) >= 0.95
    # without a document nothing is kept; another document or seed has its own Propagator
    segment(image, strokes, "")
    segment(image, strokes, "other")
    assert session("other", "segment")["propagator"] is not propagator
    segment(image, strokes, "doc", seed=1)
    assert session("doc", "segment")["propagator"] is not propagator
    # a changed image is a new Propagator too
    new = segment(image[::-1].copy(), strokes, "doc", seed=1)
    assert new.shape == first.shape
    clear_sessions()


def test_sessions_are_bounded_and_dropped_on_failure(scene):
    image, strokes, _ = scene
    clear_sessions()
    for i in range(MAX_SESSIONS + 2):
        session(f"d{i}", "segment")["x"] = i
    assert session("d0", "segment") == {}   # the oldest ones went first
    assert session(f"d{MAX_SESSIONS + 1}", "segment") == {"x": MAX_SESSIONS + 1}
    clear_sessions()
    segment(image, strokes, "doc")
    assert "propagator" in session("doc", "segment")

    def cancel(fraction, message):
        raise patina.Cancelled("stop")

    request = Request("segment", {"method": "ip"},
                      {"image": from_array(image), "scribbles": from_array(scene[2])},
                      document="doc")
    with pytest.raises(patina.Cancelled, match=r"^Segment by Scribbles was cancelled$"):
        run_job(request, cancel)
    assert session("doc", "segment") == {}  # a half-updated model is not kept
    clear_sessions()


def test_kept_bridge_keeps_the_session_and_survives_cancel_and_death(scene):
    import sys

    from patina.hosts import Bridge, JobCancelled, JobError

    image, strokes, more = scene
    bridge = Bridge(sys.executable, patina.__version__)

    def request(scribbles):
        return Request("segment", {"method": "ip"}, {"image": from_array(image),
                                                      "scribbles": from_array(scribbles)},
                       document="doc")

    try:
        seen = []
        first = bridge.run(request(strokes), lambda f, m: seen.append(f))
        pid = bridge._proc.pid
        assert seen  # it learned
        seen.clear()
        again = bridge.run(request(strokes), lambda f, m: seen.append(f))
        # the same process, and its session answers the same strokes without learning again
        assert bridge._proc.pid == pid and seen == []
        assert again.layers[0][1] == first.layers[0][1]

        def cancel(fraction, message):
            raise JobCancelled("stop")

        with pytest.raises(JobCancelled, match="stop"):
            bridge.run(request(more), cancel)
        assert bridge.alive and bridge._proc.pid == pid
        updated = to_array(bridge.run(request(more)).layers[0][1])
        cv2.setRNGSeed(0)
        fresh = patina.segment(image, more, method="ip", seed=0)
        assert np.mean(labels(updated, fresh.colors) == fresh.labels) >= 0.95
        # a bridge that died is started again for the next job
        bridge._proc.kill()
        bridge._proc.wait()
        assert not bridge.alive
        assert bridge.run(request(strokes)).layers[0][0] == "Patina regions"
        assert bridge._proc.pid != pid
        with pytest.raises(JobError, match="no Patina job 'blur'"):
            bridge.run(Request("blur", {}, {"image": from_array(image)}))
        assert bridge.alive  # a job's error does not end the bridge
    finally:
        bridge.close()
    assert not bridge.alive
    broken = Bridge("/nonexistent/python", patina.__version__)
    with pytest.raises(JobError, match="cannot start the Patina bridge"):
        broken.run(request(strokes))


def _listener(path):
    """The process id of the bridge listening on the Unix socket ``path`` (Linux)."""
    import socket
    import struct

    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as client:
        client.connect(str(path))
        credentials = client.getsockopt(socket.SOL_SOCKET, socket.SO_PEERCRED,
                                        struct.calcsize("3i"))
    return struct.unpack("3i", credentials)[0]


def _parent(pid):
    """The parent process id of ``pid``, None once it has ended (gone, or a zombie)."""
    try:
        with open(f"/proc/{pid}/status") as status:
            fields = dict(line.split(":", 1) for line in status)
    except FileNotFoundError:
        return None
    return None if fields["State"].split()[0] == "Z" else int(fields["PPid"])


def test_a_plugin_process_that_started_a_socket_bridge_exits_cleanly(scene, tmp_path):
    """No handle on the bridge is left in the process that started it (no ResourceWarning
    "subprocess ... is still running" when it exits), and the bridge goes on serving."""
    import signal
    import subprocess
    import sys

    image, strokes, _ = scene
    np.save(tmp_path / "image.npy", image)
    np.save(tmp_path / "strokes.npy", strokes)
    path = tmp_path / "s" / "gimp.sock"
    code = f"""
import numpy as np, patina
from patina.hosts import Bridge, Request
from patina.hosts.run import from_array
rasters = {{k: from_array(np.load(r"{tmp_path}/" + k + ".npy")) for k in ("image", "strokes")}}
rasters["scribbles"] = rasters.pop("strokes")
bridge = Bridge(r"{sys.executable}", patina.__version__, socket=r"{path}")
print(bridge.run(Request("segment", {{"method": "ip"}}, rasters)).layers[0][0])
bridge.close()
"""
    out = subprocess.run([sys.executable, "-W", "always", "-c", code], capture_output=True,
                         text=True, timeout=300)
    try:
        assert out.returncode == 0 and out.stdout.strip() == "Patina regions", out.stderr
        assert "ResourceWarning" not in out.stderr, out.stderr
        assert _parent(_listener(path)) is not None  # still there for the next run
    finally:
        os.kill(_listener(path), signal.SIGTERM)


def test_socket_bridge_outlives_its_clients_and_ends_with_the_host(scene, tmp_path):
    import subprocess
    import sys
    import time

    from patina.hosts import Bridge
    from patina.hosts.remote import session_socket

    image, strokes, _ = scene
    host = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"])
    path = tmp_path / "s" / "gimp.sock"
    request = Request("segment", {"method": "ip"}, {"image": from_array(image),
                                                    "scribbles": from_array(strokes)},
                      document="doc")
    try:
        seen = []
        first = Bridge(sys.executable, patina.__version__, socket=path, parent=host.pid)
        result = first.run(request, lambda f, m: seen.append(f))
        first.close()  # this plug-in process is done; the bridge stays
        assert seen and path.exists()
        bridge = _listener(path)  # detached: in a session of its own, not a child of ours
        assert _parent(bridge) != os.getpid() and os.getsid(bridge) == bridge
        # the next plug-in process finds the bridge there, and its session
        seen.clear()
        second = Bridge(sys.executable, patina.__version__, socket=path, parent=host.pid)
        again = second.run(request, lambda f, m: seen.append(f))
        assert seen == [] and again.layers[0][1] == result.layers[0][1]
        assert second._proc is None  # it did not start another
    finally:
        host.kill()
        host.wait()
    for _ in range(100):  # the host has gone: so does the bridge, and its socket
        if not path.exists() and _parent(bridge) is None:
            break
        time.sleep(0.1)
    assert not path.exists() and _parent(bridge) is None
    where = session_socket("gimp", 12, "/usr/bin/python3", "1.0")
    assert where.name.startswith("gimp-12-") and where.suffix == ".sock"
    assert where != session_socket("gimp", 12, "/opt/venv/bin/python", "1.0")


def test_socket_bridge_survives_a_client_that_hangs_up_mid_job(scene, tmp_path):
    import socket
    import subprocess
    import sys
    import time

    from patina.hosts import Bridge, save_request

    image, strokes, _ = scene
    path = tmp_path / "b.sock"
    server = subprocess.Popen([sys.executable, "-m", "patina.hosts.server", "--serve", "--socket",
                               str(path)])
    try:
        for _ in range(600):
            if path.exists():
                break
            time.sleep(0.1)
        request = Request("segment", {"method": "deepprop"}, {
            "image": from_array(image), "scribbles": from_array(strokes)}, document="d")
        folder = tmp_path / "job"
        folder.mkdir()
        save_request(folder, request, patina.__version__)
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as client:
            client.connect(str(path))  # the path shows once the server listens
            client.sendall(f"run {folder}\n".encode())
            with client.makefile("r", encoding="utf-8") as stream:
                assert stream.readline().startswith("progress")  # at work: the host dies
        # the job stops and the bridge serves the next host
        result = Bridge(sys.executable, patina.__version__, socket=path).run(
            Request("segment", {"method": "ip"}, request.rasters))
        assert result.layers[0][0] == "Patina regions" and server.poll() is None
    finally:
        server.kill()
        server.wait()
