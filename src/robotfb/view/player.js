// robotfb's player for the 3-D view: the Meshcat scene, then real-time playback with a slider.
// ROBOTFB holds: scene (msgpack commands, base64), paths (one per transformed object), poses
// (float32, per frame and path the 12 non-constant entries of a column-major 4x4, base64), times (s), trace (path of the
// end-effector trace line), target and reach (m, for the camera).
(function () {
  "use strict";
  const D = ROBOTFB;
  const viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
  window.viewer = viewer;
  function bytes(b64) {
    const s = atob(b64);
    const a = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) a[i] = s.charCodeAt(i);
    return a;
  }
  for (const c of D.scene) {
    if (typeof c === "string") viewer.handle_command_bytearray(bytes(c));
    else viewer.handle_command(c);
  }
  const poses = new Float32Array(bytes(D.poses).buffer);
  const M = new Float32Array(16);
  M[15] = 1;
  const KEEP = [0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14];
  const G = D.paths.length, N = D.times.length;
  const split = (p) => p.split("/").filter((s) => s.length > 0);
  const paths = D.paths.map(split);
  const trace = split(D.trace).concat(["<object>"]);
  const slider = document.getElementById("slider");
  const label = document.getElementById("time");
  const play = document.getElementById("play");
  const speed = document.getElementById("speed");
  // camera: OrbitControls turn about the origin, so the scene (robot, paths, axes) is
  // shifted to put the middle of the task there; the camera stands in front of the task
  // (world -y), a little above, at a distance from the reach. Its parent node is y-up:
  // world (x, y, z) is (x, z, -y) there.
  const R = D.reach, T = D.target;
  const shift = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, -T[0], -T[1], -T[2], 1];
  for (const p of [["meshcat"], ["Axes"]]) viewer.set_transform(p, shift);
  viewer.set_property(["Cameras", "default", "rotated", "<object>"], "position",
                      [0.5 * R, 0.9 * R, 1.5 * R]);
  viewer.controls.update();
  // a light background (for print): Meshcat's own hidden, the page's gradient shows through
  viewer.set_property(["Background"], "visible", false);
  // Meshcat's 20 m grid does not sit at the robot's base once the scene is shifted: hidden
  // (the axes triad at the base stays)
  viewer.set_property(["Grid"], "visible", false);
  let k = 0;
  function show(i) {
    k = Math.max(0, Math.min(N - 1, i));
    for (let g = 0; g < G; g++) {
      const o = (k * G + g) * 12;
      for (let j = 0; j < 12; j++) M[KEEP[j]] = poses[o + j];
      viewer.set_transform(paths[g], Array.from(M));
    }
    const node = viewer.scene_tree.find(trace);
    if (node.object && node.object.geometry) node.object.geometry.setDrawRange(0, k + 1);
    slider.value = String(k);
    label.textContent = "t = " + D.times[k].toFixed(3) + " s";
    viewer.set_dirty();
    window.robotfbFrame = k;
  }
  // paused at the start when embedded in a report or opened as PAGE.html#paused
  let playing = !location.hash.includes("paused") && document.body.dataset.embedded !== "1";
  let wall0 = null, sim0 = 0;
  play.textContent = playing ? "pause" : "play";
  function restart() { wall0 = null; }
  function tick(now) {
    if (playing) {
      if (wall0 === null) { wall0 = now; sim0 = D.times[k]; }
      const t = sim0 + ((now - wall0) / 1000) * parseFloat(speed.value);
      let i = k;
      while (i < N - 1 && D.times[i + 1] <= t) i++;
      if (i !== k) show(i);
      if (k >= N - 1) { playing = false; play.textContent = "play"; }
    }
    requestAnimationFrame(tick);
  }
  slider.addEventListener("input", () => { restart(); show(parseInt(slider.value, 10)); });
  speed.addEventListener("change", restart);
  play.addEventListener("click", () => {
    playing = !playing;
    if (playing && k >= N - 1) show(0);
    restart();
    play.textContent = playing ? "pause" : "play";
  });
  window.robotfbShow = show;
  show(0);
  requestAnimationFrame(tick);
})();
