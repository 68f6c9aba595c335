"""``robotfb animate``: a saved run as a self-contained 3-D view in one HTML file.

The scene is Meshcat's (the viewer of Pinocchio and Drake): Pinocchio's
``MeshcatVisualizer`` loads the robot's visual geometry (:mod:`robotfb.view.scene`) into a
recorder instead of a Meshcat server, and the recorded commands are embedded in the page with
Meshcat's own viewer script (``meshcat/viewer/dist/main.min.js``, three.js inside), so the page
needs no server and makes no network request. Added: the desired path xd (dashed orange), the
end-effector trace x (blue, drawn up to the current time) and a marker at xd(t).

Playback is in real time (speed selectable) with a time slider; the run is decimated to
:data:`FPS` frames per second of simulated time (each frame is the recorded sample at or after
its time), and each frame stores one 4x4 transform per geometry (float32).
"""

from __future__ import annotations

import base64
import json
from pathlib import Path
from typing import Any

import numpy as np

#: frames per second of simulated time in the page (the display rate)
FPS = 50.0
#: colours (0xRRGGBB) of the desired path, the trace and the desired-position marker
XD_COLOR, TRACE_COLOR = 0xFF8800, 0x1F77B4
_ROOT = "/meshcat"


class _Recorder:
    """Stands in for a Meshcat server window: keeps every command Pinocchio sends."""

    def __init__(self) -> None:
        self.commands: list[dict[str, Any]] = []

    def send(self, command: Any) -> None:
        self.commands.append(command.lower())


def frame_indices(t: np.ndarray, fps: float = FPS) -> np.ndarray:
    """Indices of the samples shown: the first sample at or after each 1/fps step, and the
    last sample."""
    if t.size == 0:
        return np.zeros(0, int)
    grid = np.arange(float(t[0]), float(t[-1]), 1.0 / fps)
    idx = np.searchsorted(t, grid, side="left")
    return np.unique(np.concatenate([idx[idx < t.size], [t.size - 1]]))


def _b64(data: bytes) -> str:
    return base64.b64encode(data).decode("ascii")


def _line(points: np.ndarray, color: int, dashed: bool = False) -> Any:
    import meshcat.geometry as mg

    mat = mg.LineBasicMaterial(color=color, linewidth=2)
    if dashed:
        mat = mg.LineBasicMaterial(color=color, linewidth=1)
    return mg.Line(mg.PointsGeometry(np.ascontiguousarray(points.T, np.float32)), mat)


def build(res: Any, fps: float = FPS) -> dict[str, Any]:
    """The page's content: scene commands (msgpack, base64), geometry paths, per-frame
    transforms (float32, the 12 non-constant entries of each 4x4, base64), frame times and
    the description shown on the page."""
    import meshcat
    import meshcat.geometry as mg
    import pinocchio as pin
    import umsgpack
    from pinocchio.visualize import MeshcatVisualizer

    from robotfb.plots import title
    from robotfb.view.scene import robot_scene, task_to_world

    scene = robot_scene(res)
    rec = _Recorder()
    vis = meshcat.Visualizer(window=rec)
    viz = MeshcatVisualizer(scene.model, None, scene.geometry)
    viz.initViewer(viewer=vis)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a geometry meshcat cannot show is skipped
        viz.loadViewerModel(rootNodeName="robot")
    idx = frame_indices(res.t, fps)
    xd = task_to_world(scene, res.xd[idx]) if res.xd.size else np.zeros((idx.size, 3))
    x = task_to_world(scene, res.x[idx]) if res.x.size else np.zeros((idx.size, 3))
    vis["paths/desired"].set_object(_line(xd, XD_COLOR, dashed=True))
    vis["paths/trace"].set_object(_line(x, TRACE_COLOR))
    reach = float(np.ptp(np.vstack([xd, x]), axis=0).max()) if idx.size else 0.1
    marker = mg.Sphere(max(0.008, 0.03 * reach))
    vis["paths/xd_marker"].set_object(marker, mg.MeshLambertMaterial(color=XD_COLOR))
    scene_cmds = list(rec.commands)
    rec.commands.clear()
    paths: list[str] = []
    mats = []
    for k in idx:
        rec.commands.clear()
        viz.display(np.asarray(res.q[k], float))
        cmds = [c for c in rec.commands if c["type"] == "set_transform"]
        if not paths:
            paths = [c["path"] for c in cmds]
        mats.append([c["matrix"] for c in cmds])
    T = np.asarray(mats, np.float32).reshape(idx.size, len(paths), 16)
    # the camera's distance: from the middle of the task to the farthest body origin or path
    # point (column-major: entries 12-14 are the translation)
    target = np.vstack([xd, x]).mean(axis=0) if idx.size else np.zeros(3)
    pts = np.vstack([T[0, :, 12:15].astype(float), xd, x]) if idx.size else np.zeros((1, 3))
    view = max(float(np.linalg.norm(pts - target, axis=1).max()), 0.2)
    # the desired-position marker as one more transformed path
    mk = np.tile(np.eye(4, dtype=np.float32).T.reshape(16), (idx.size, 1))
    mk[:, 12:15] = xd
    T = np.concatenate([T, mk[:, None, :]], axis=1)
    # column-major 4x4: entries 3, 7, 11 are 0 and 15 is 1 for every rigid transform (with
    # scale): keep the other 12
    T = T[:, :, [0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14]]
    paths.append(f"{_ROOT}/paths/xd_marker")
    del pin
    return {
        "scene": [_command(c, umsgpack) for c in scene_cmds],
        "paths": paths,
        "poses": _b64(np.ascontiguousarray(T).tobytes()),
        "times": [round(float(v), 6) for v in res.t[idx]],
        "trace": f"{_ROOT}/paths/trace",
        "title": title(res).replace("\n", "; "),
        "source": scene.source,
        "notes": scene.notes,
        "target": [float(v) for v in target],
        "reach": view,
    }


def _command(cmd: dict[str, Any], umsgpack: Any) -> Any:
    """A scene command for the page: plain JSON when it holds only text and numbers (a
    Collada mesh is text: no base64 overhead), else msgpack in base64 (binary arrays)."""
    try:
        return json.loads(json.dumps(cmd))
    except (TypeError, ValueError):
        return _b64(umsgpack.packb(cmd))


def _viewer_js() -> str:
    import meshcat

    return (Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text()


PLAYER_JS = Path(__file__).with_name("player.js")


def html(res: Any, fps: float = FPS, embedded: bool = False) -> str:
    """The self-contained page of the run's 3-D view (module docstring)."""
    content = build(res, fps)
    notes = "; ".join(content["notes"])
    info = (
        f"{len(content['times'])} frames at {fps:g} frames/s of simulated time; robot drawn "
        f"from {content['source']}{f' ({notes})' if notes else ''}"
    )
    data = json.dumps(content, separators=(",", ":"))
    viewer = _viewer_js().replace("</script", "<\\/script")
    player = PLAYER_JS.read_text()
    esc = _escape
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>robotfb 3-D view: {esc(content["title"])}</title>
<style>
html, body {{ margin: 0; height: 100%; font: 13px sans-serif; }}
#meshcat-pane {{ position: absolute; top: 0; left: 0; right: 0; bottom: 64px;
  background: linear-gradient(#f4f6fa, #a9b3c3); }}
#bar {{ position: absolute; left: 0; right: 0; bottom: 0; height: 64px; padding: 4px 10px;
  box-sizing: border-box; background: #f4f4f4; border-top: 1px solid #ccc; }}
#bar input[type=range] {{ width: 55%; vertical-align: middle; }}
#info {{ color: #555; font-size: 11px; white-space: nowrap; overflow: hidden; }}
.legend-xd {{ color: #ff8800; }} .legend-x {{ color: #1f77b4; }}
</style></head>
<body data-embedded="{int(embedded)}">
<div id="meshcat-pane"></div>
<div id="bar">
 <button id="play" type="button">pause</button>
 <input id="slider" type="range" min="0" max="{len(content["times"]) - 1}" value="0" step="1"
  aria-label="time">
 <span id="time">t = 0.000 s</span>
 <label>speed <select id="speed"><option>0.25</option><option>0.5</option>
  <option selected>1</option><option>2</option><option>5</option></select></label>
 <div id="info">{esc(content["title"])}. <span class="legend-xd">- - desired path xd</span>,
  <span class="legend-x">— end-effector trace x</span>. {esc(info)}.</div>
</div>
<script>{viewer}</script>
<script>const ROBOTFB = {data};</script>
<script>{player}</script>
</body></html>
"""


def _escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def write(res: Any, path: str | Path, fps: float = FPS) -> tuple[Path, int]:
    """Write the 3-D view of ``res`` to ``path`` (.html); returns the path and its size in
    bytes."""
    p = Path(path)
    if p.suffix.lower() not in (".html", ".htm"):
        raise ValueError(f"{p}: the 3-D view is an .html file")
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(html(res, fps), encoding="utf-8")
    return p, p.stat().st_size
