// The limb at a given time: its pose from the run's segment angles, M(theta), and the two
// drawings (the sagittal plane on one canvas, a rotatable 3D view on the other).
//
// Frame: x anterior (right), y up, origin at the base joint (shoulder, hip, or the knee of the
// seated model, whose thigh is fixed and horizontal). Segment angles theta_i are absolute, from
// the downward vertical, counter-clockwise (anterior) positive, as in limbsim.physics.dynamics: the
// distal end of segment i is at its proximal end + l_i (sin theta_i, -cos theta_i).
//
// The two-angle knee (geometry form "spherical", model knee-spherical) is not a planar chain: its
// shank hangs from the knee along e = (sin th cos ph, sin th sin ph, -cos th) in the world frame
// of rotate() (X anterior, Y lateral, Z up), th and ph from the run's theta_deg and phi_deg; the
// 2D view shows its sagittal (X-Z) projection with a top view (X-Y) inset.

const SEGMENT_COLOURS = ["#3566b0", "#e07b28", "#3f9a55"];
const TRUNK_FRACTION = 0.288; // shoulder-to-hip (trunk) length / body height (Drillis & Contini)
const TRAIL_S = 1.5; // the two-angle knee's ankle trail: the last TRAIL_S seconds
const GUIDE = "rgba(107, 116, 128, 0.22)";

/** Linear interpolation position of `time` in the increasing array `t`: [index, fraction]. */
export function locate(t, time) {
  const n = t.length;
  if (n === 0) return [0, 0];
  if (time <= t[0]) return [0, 0];
  if (time >= t[n - 1]) return [n - 1, 0];
  let lo = 0;
  let hi = n - 1;
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (t[mid] <= time) lo = mid;
    else hi = mid;
  }
  return [lo, (time - t[lo]) / (t[hi] - t[lo])];
}

function lerp(series, k, alpha) {
  return alpha === 0 || k + 1 >= series.length ? series[k] : series[k] + alpha * (series[k + 1] - series[k]);
}

/** Everything the drawings need from one /api/simulate answer, computed once per run. */
export function prepare(run) {
  const geometry = run.geometry;
  if (geometry.form === "spherical") return prepareSpherical(run);
  const t = run.columns.time_s;
  const lengths = geometry.segments.map((s) => s.length_m);
  const prep = {
    model: run.model,
    joints: run.joints,
    t,
    lengths,
    com: geometry.segments.map((s) => s.com_m),
    comOffset: geometry.segments.map((s) => s.com_offset_m || 0),
    foot: geometry.foot || null,
    names: geometry.segments.map((s) => s.name),
    n: lengths.length,
    theta: geometry.segment_angles_rad,
    base: geometry.base_rad,
    sigma: geometry.sigma,
    A: geometry.mass_matrix.A,
    B: geometry.mass_matrix.B,
    thigh: geometry.thigh_length_m || 0,
    height: run.summary.scenario ? run.summary.scenario.subject.height_m : 1.7,
    angles: run.joints.map((j) => run.columns[`${j}_deg`]),
    targets: run.joints.map((j) => run.columns[`${j}_active_target_deg`] || null),
  };
  prep.reach = lengths.reduce((a, b) => a + b, 0);
  prep.hasTargets = prep.targets.some((s) => s !== null);
  // the path of the limb's tip (hand, toe), for the trail
  const samples = t.length;
  prep.trailX = new Float64Array(samples);
  prep.trailY = new Float64Array(samples);
  for (let k = 0; k < samples; k += 1) {
    const [x, y] = outline(prep, prep.theta.map((series) => series[k])).tip;
    prep.trailX[k] = x;
    prep.trailY[k] = y;
  }
  return prep;
}

/**
 * The two-angle knee's drawing data: the shank's unit axis e at every sent sample (from the
 * theta_deg and phi_deg columns), its length, the COM's distance along e, M(theta)'s constants.
 */
function prepareSpherical(run) {
  const geometry = run.geometry;
  const t = run.columns.time_s;
  const theta = run.columns.theta_deg;
  const phi = run.columns.phi_deg;
  const segment = geometry.segments[0];
  const mm = geometry.mass_matrix;
  const samples = t.length;
  const ex = new Float64Array(samples);
  const ey = new Float64Array(samples);
  const ez = new Float64Array(samples);
  for (let k = 0; k < samples; k += 1) {
    const th = (theta[k] * Math.PI) / 180;
    const ph = (phi[k] * Math.PI) / 180;
    ex[k] = Math.sin(th) * Math.cos(ph);
    ey[k] = Math.sin(th) * Math.sin(ph);
    ez[k] = -Math.cos(th);
  }
  const length = segment.length_m;
  const thigh = geometry.thigh_length_m || 0;
  return {
    spherical: true,
    model: run.model,
    joints: run.joints,
    t,
    n: 1,
    names: [segment.name],
    length,
    comDistance: geometry.com_distance_m ?? Math.hypot(segment.com_m, segment.com_offset_m || 0),
    thigh,
    reach: length,
    height: run.summary.scenario ? run.summary.scenario.subject.height_m : 1.7,
    angles: run.joints.map((j) => run.columns[`${j}_deg`]),
    theta,
    ex,
    ey,
    ez,
    mass: { rigid: Boolean(mm.rigid), D: mm.D, J: mm.J, Ia: mm.I_a || 0 },
    massNames: mm.coordinates || (mm.rigid ? ["theta", "phi", "psi"] : ["theta", "phi"]),
    hasTargets: false,
  };
}

/** The pose at `time`: sample index and fraction, segment angles, joint angles, target angles. */
export function poseAt(prep, time) {
  const [k, alpha] = locate(prep.t, time);
  if (prep.spherical) {
    // interpolate the axis itself (phi jumps by 180 deg where the shank crosses the vertical)
    let e = [lerp(prep.ex, k, alpha), lerp(prep.ey, k, alpha), lerp(prep.ez, k, alpha)];
    const norm = Math.hypot(e[0], e[1], e[2]) || 1;
    e = e.map((v) => v / norm);
    return {
      k, alpha, time, e,
      q: prep.angles.map((series) => lerp(series, k, alpha)),
      thetaRad: (lerp(prep.theta, k, alpha) * Math.PI) / 180,
      ankle: e.map((v) => prep.length * v),
      com: e.map((v) => prep.comDistance * v),
      targetTheta: null,
    };
  }
  const theta = prep.theta.map((series) => lerp(series, k, alpha));
  const q = prep.angles.map((series) => lerp(series, k, alpha));
  let targetTheta = null;
  if (prep.hasTargets) {
    targetTheta = [];
    let previous = prep.base;
    for (let i = 0; i < prep.n; i += 1) {
      const series = prep.targets[i];
      const qi = series ? lerp(series, k, alpha) : q[i];
      previous += prep.sigma[i] * (qi * Math.PI) / 180;
      targetTheta.push(previous);
    }
  }
  return { k, alpha, time, theta, q, targetTheta };
}

/**
 * M(theta) of a planar chain from its constants A, B (kg m^2):
 * M_ii = A_ii, M_ij = M_ji = A_ij cos(theta_i - theta_j) + B_ij sin(theta_i - theta_j) (i < j).
 */
export function massMatrix(A, B, theta) {
  const n = theta.length;
  const M = [];
  for (let i = 0; i < n; i += 1) M.push(new Array(n).fill(0));
  for (let i = 0; i < n; i += 1) {
    M[i][i] = A[i][i];
    for (let j = i + 1; j < n; j += 1) {
      const d = theta[i] - theta[j];
      M[i][j] = A[i][j] * Math.cos(d) + B[i][j] * Math.sin(d);
      M[j][i] = M[i][j];
    }
  }
  return M;
}

/**
 * M of the two-angle knee at polar angle `theta` (rad): the course's [[D, 0], [0, J sin^2 th]]
 * in (theta, phi), or the rigid axisymmetric shank's, in (theta, phi, psi),
 * [[D, 0, 0], [0, D sin^2 th + I_a cos^2 th, I_a cos th], [0, I_a cos th, I_a]].
 */
export function sphericalMassMatrix(mass, theta) {
  const s = Math.sin(theta);
  const c = Math.cos(theta);
  if (!mass.rigid) return [[mass.D, 0], [0, mass.J * s * s]];
  const { D, Ia } = mass;
  return [[D, 0, 0], [0, D * s * s + Ia * c * c, Ia * c], [0, Ia * c, Ia]];
}

/** M at `pose`, for either form: a chain's in its segment angles, the two-angle knee's. */
export function massMatrixAt(prep, pose) {
  return prep.spherical ? sphericalMassMatrix(prep.mass, pose.thetaRad) : massMatrix(prep.A, prep.B, pose.theta);
}

/** Points of the chain for segment angles `theta`: base joint, distal joints, end point. */
export function chainPoints(lengths, theta) {
  const points = [[0, 0]];
  let x = 0;
  let y = 0;
  for (let i = 0; i < lengths.length; i += 1) {
    x += lengths[i] * Math.sin(theta[i]);
    y -= lengths[i] * Math.cos(theta[i]);
    points.push([x, y]);
  }
  return points;
}

/** A point of segment i: `along` its axis from `origin` and `across` it (anterior when hanging). */
function segmentPoint(origin, theta, along, across) {
  const s = Math.sin(theta);
  const c = Math.cos(theta);
  return [origin[0] + along * s + across * c, origin[1] - along * c + across * s];
}

/**
 * What to draw for segment angles `theta`: bones [a, b, colour], the foot as a polygon, the joint
 * dots, the COMs and the tip. A foot segment's axis continues the shank (see limbsim.app.server), so it
 * is drawn as the triangle ankle - heel - toe rather than as its axis.
 */
export function outline(prep, theta) {
  const points = chainPoints(prep.lengths, theta);
  const bones = [];
  const feet = [];
  let dots = points;
  let tip = points[points.length - 1];
  for (let i = 0; i < prep.n; i += 1) {
    const colour = SEGMENT_COLOURS[i % SEGMENT_COLOURS.length];
    const foot = prep.foot && prep.foot.segment === i ? prep.foot : null;
    if (!foot) {
      bones.push([points[i], points[i + 1], colour]);
      continue;
    }
    const along = foot.ankle_along_m;
    const ankle = segmentPoint(points[i], theta[i], along, 0);
    const heel = segmentPoint(points[i], theta[i], along + foot.heel[0], foot.heel[1]);
    const toe = segmentPoint(points[i], theta[i], along + foot.toe[0], foot.toe[1]);
    if (along > 0) bones.push([points[i], ankle, colour]);
    feet.push([[ankle, heel, toe], colour]);
    dots = points.slice(0, i + 1).concat(along > 0 ? [ankle] : []);
    tip = toe;
  }
  const coms = theta.map((th, i) => segmentPoint(points[i], th, prep.com[i], prep.comOffset[i]));
  return { bones, feet, dots, coms, tip };
}

/** Size the canvas's backing store to its CSS box at the display's pixel ratio. */
export function fitCanvas(canvas) {
  const ratio = window.devicePixelRatio || 1;
  const w = canvas.clientWidth;
  const h = canvas.clientHeight;
  const bw = Math.max(1, Math.round(w * ratio));
  const bh = Math.max(1, Math.round(h * ratio));
  if (canvas.width !== bw || canvas.height !== bh) {
    canvas.width = bw;
    canvas.height = bh;
  }
  const ctx = canvas.getContext("2d");
  ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
  ctx.clearRect(0, 0, w, h);
  return { ctx, w, h };
}

/** The fixed body parts drawn for context, as line segments [[x0, y0], [x1, y1]] in metres. */
function context(prep) {
  const trunk = TRUNK_FRACTION * prep.height;
  if (prep.model === "knee" || prep.model === "knee-spherical") {
    // the thigh from the hip to the knee at the base angle (pi/2: horizontal; environment.thigh_deg tilts it)
    const b = prep.model === "knee" && Number.isFinite(prep.base) ? prep.base : Math.PI / 2;
    const along = [Math.sin(b), -Math.cos(b)];
    const hip = [-prep.thigh * along[0], -prep.thigh * along[1]];
    return { lines: [[hip, [0, 0]], [hip, [hip[0], hip[1] + trunk]]], head: null,
      seat: { hip, along } };
  }
  if (prep.model === "arm") {
    // head centre 0.117 BH above the shoulder, radius 0.065 BH (Drillis & Contini proportions)
    return { lines: [[[0, 0], [0, -trunk]]], head: { centre: [0, 0.117 * prep.height],
      radius: 0.065 * prep.height }, seat: false };
  }
  return { lines: [[[0, 0], [0, trunk]]], head: null, seat: false };
}

function strokeSegment(ctx, a, b, colour, width, dash = []) {
  ctx.save();
  ctx.strokeStyle = colour;
  ctx.lineWidth = width;
  ctx.lineCap = "round";
  ctx.setLineDash(dash);
  ctx.beginPath();
  ctx.moveTo(a[0], a[1]);
  ctx.lineTo(b[0], b[1]);
  ctx.stroke();
  ctx.restore();
}

function fillPolygon(ctx, corners, colour) {
  ctx.beginPath();
  corners.forEach(([x, y], i) => (i === 0 ? ctx.moveTo(x, y) : ctx.lineTo(x, y)));
  ctx.closePath();
  ctx.fillStyle = colour;
  ctx.fill();
}

function strokePolygon(ctx, corners, colour, dash = []) {
  ctx.save();
  ctx.beginPath();
  corners.forEach(([x, y], i) => (i === 0 ? ctx.moveTo(x, y) : ctx.lineTo(x, y)));
  ctx.closePath();
  ctx.strokeStyle = colour;
  ctx.lineWidth = 2;
  ctx.setLineDash(dash);
  ctx.stroke();
  ctx.restore();
}

function dot(ctx, p, radius, fill, stroke) {
  ctx.beginPath();
  ctx.arc(p[0], p[1], radius, 0, 2 * Math.PI);
  ctx.fillStyle = fill;
  ctx.fill();
  if (stroke) {
    ctx.strokeStyle = stroke;
    ctx.lineWidth = 1.5;
    ctx.stroke();
  }
}

/**
 * Draw the sagittal-plane view of `pose` on `canvas`. For the two-angle knee, returns where it
 * drew the shank's side view (canvas CSS pixels; x to the right, z up from `origin`).
 */
export function drawLimb2D(canvas, prep, pose) {
  if (prep.spherical) return drawSpherical2D(canvas, prep, pose);
  const { ctx, w, h } = fitCanvas(canvas);
  const knee = prep.model === "knee";
  const reach = knee ? Math.max(prep.reach, prep.thigh) : prep.reach;
  const scale = (Math.min(w, h) * (knee ? 0.42 : 0.45)) / reach;
  const ox = knee ? w * 0.56 : w / 2;
  const oy = knee ? h * 0.4 : h / 2;
  const toScreen = ([x, y]) => [ox + scale * x, oy - scale * y];

  // ground reference: a light grid every 10 cm
  drawGrid(ctx, w, h, ox, oy, 0.1 * scale);

  const body = context(prep);
  if (body.seat) {
    // the seat under the thigh (along it, 6 cm below its axis) and the chair's leg at the hip
    const { hip, along } = body.seat;
    const below = [along[1], -along[0]];
    const at = (s, d) => [hip[0] + s * along[0] + d * below[0], hip[1] + s * along[1] + d * below[1]];
    strokeSegment(ctx, toScreen(at(-0.04, 0.06)), toScreen(at(prep.thigh - 0.06, 0.06)), "#d9dde3",
      0.05 * scale);
    const [sx, sy] = toScreen([hip[0] - 0.04, hip[1] - 0.035]);
    ctx.fillStyle = "#d9dde3";
    ctx.fillRect(sx, sy, scale * 0.04, scale * prep.reach * 0.95);
  }
  for (const [a, b] of body.lines) strokeSegment(ctx, toScreen(a), toScreen(b), "#c3c8d0", 0.06 * scale);
  if (body.head) dot(ctx, toScreen(body.head.centre), body.head.radius * scale, "#d9dde3", null);

  // the end point's path up to now
  ctx.strokeStyle = "rgba(53, 102, 176, 0.25)";
  ctx.lineWidth = 1.5;
  ctx.beginPath();
  for (let k = 0; k <= pose.k; k += 1) {
    const [x, y] = toScreen([prep.trailX[k], prep.trailY[k]]);
    if (k === 0) ctx.moveTo(x, y);
    else ctx.lineTo(x, y);
  }
  ctx.stroke();

  if (pose.targetTheta) {
    const ghost = outline(prep, pose.targetTheta);
    for (const [a, b] of ghost.bones) strokeSegment(ctx, toScreen(a), toScreen(b), "#9aa3ad", 2, [6, 5]);
    for (const [corners] of ghost.feet) strokePolygon(ctx, corners.map(toScreen), "#9aa3ad", [6, 5]);
  }
  const shape = outline(prep, pose.theta);
  for (const [corners, colour] of shape.feet) fillPolygon(ctx, corners.map(toScreen), colour);
  for (const [a, b, colour] of shape.bones) {
    strokeSegment(ctx, toScreen(a), toScreen(b), colour, Math.max(4, 0.035 * scale));
  }
  for (const c of shape.coms) dot(ctx, toScreen(c), 3.5, "#1d232b", null);
  shape.dots.forEach((p, i) => dot(ctx, toScreen(p), i === prep.n ? 4 : 6, "#ffffff", "#1d232b"));

  ctx.fillStyle = "#1d232b";
  ctx.font = "13px system-ui, sans-serif";
  ctx.fillText(`t = ${pose.time.toFixed(3)} s`, 10, 18);
  prep.joints.forEach((joint, i) => ctx.fillText(`${joint} ${pose.q[i].toFixed(1)}°`, 10, 36 + 16 * i));
  if (pose.targetTheta) {
    ctx.fillStyle = "#6b7480";
    ctx.fillText("dashed: PD target", 10, 36 + 16 * prep.n);
  }
}

/**
 * Rotate a world point (X anterior, Y medial-lateral, Z up) into view coordinates: yaw about the
 * vertical Z, then pitch about the screen's horizontal axis, then roll about the view axis.
 * Returns [right, depth, up]; yaw = pitch = roll = 0 looks at the sagittal plane as the 2D view.
 */
export function rotate([x, y, z], yawDeg, pitchDeg, rollDeg) {
  const [cy, sy] = [Math.cos((yawDeg * Math.PI) / 180), Math.sin((yawDeg * Math.PI) / 180)];
  const [cp, sp] = [Math.cos((pitchDeg * Math.PI) / 180), Math.sin((pitchDeg * Math.PI) / 180)];
  const [cr, sr] = [Math.cos((rollDeg * Math.PI) / 180), Math.sin((rollDeg * Math.PI) / 180)];
  // yaw about Z (vertical)
  const x1 = x * cy - y * sy;
  const y1 = x * sy + y * cy;
  const z1 = z;
  // pitch about X (the screen's horizontal axis)
  const y2 = y1 * cp - z1 * sp;
  const z2 = y1 * sp + z1 * cp;
  // roll about Y (the view axis)
  const x3 = x1 * cr + z2 * sr;
  const z3 = -x1 * sr + z2 * cr;
  return [x3, y2, z3];
}

/**
 * Draw the limb in 3D (planar motion in the X-Z plane) seen from yaw, pitch, roll (deg). Returns
 * where it drew (canvas CSS pixels, for the console and the browser tests): the view's centre and
 * scale (px per m) and, for the two-angle knee, the knee, COM and ankle (and the ankle in metres).
 */
export function drawLimb3D(canvas, prep, pose, view) {
  if (prep.spherical) return drawSpherical3D(canvas, prep, pose, view);
  const { ctx, w, h } = fitCanvas(canvas);
  const knee = prep.model === "knee";
  const reach = knee ? Math.max(prep.reach, prep.thigh) : prep.reach;
  const scale = (Math.min(w, h) * 0.36) / reach;
  const project = (p) => {
    const [right, , up] = rotate(p, view.yaw, view.pitch, view.roll);
    return [w / 2 + scale * right, h / 2 - scale * up];
  };
  const line = (a, b, colour, width) => {
    const pa = project(a);
    const pb = project(b);
    strokeSegment(ctx, pa, pb, colour, width);
  };
  const floor = -(knee ? prep.reach : reach) * 1.05;
  // the floor grid and the plane of motion
  for (let i = -4; i <= 4; i += 1) {
    const s = (i / 4) * reach;
    line([s, -reach, floor], [s, reach, floor], "#e3e6ea", 1);
    line([-reach, s, floor], [reach, s, floor], "#e3e6ea", 1);
  }
  ctx.fillStyle = "rgba(53, 102, 176, 0.06)";
  ctx.beginPath();
  [[-reach, 0, floor], [reach, 0, floor], [reach, 0, reach], [-reach, 0, reach]].forEach((p, i) => {
    const [sx, sy] = project(p);
    if (i === 0) ctx.moveTo(sx, sy);
    else ctx.lineTo(sx, sy);
  });
  ctx.closePath();
  ctx.fill();

  drawAxes(ctx, line, project, 0.45 * reach);

  const to3 = ([x, y]) => [x, 0, y];
  for (const [a, b] of context(prep).lines) line(to3(a), to3(b), "#c3c8d0", 5);
  const shape = outline(prep, pose.theta);
  for (const [corners, colour] of shape.feet) fillPolygon(ctx, corners.map((p) => project(to3(p))), colour);
  for (const [a, b, colour] of shape.bones) line(to3(a), to3(b), colour, 6);
  for (const p of shape.dots) dot(ctx, project(to3(p)), 4.5, "#ffffff", "#1d232b");
  ctx.fillStyle = "#1d232b";
  ctx.font = "12px system-ui, sans-serif";
  ctx.fillText(`yaw ${view.yaw}°  pitch ${view.pitch}°  roll ${view.roll}°`, 10, h - 10);
  return { time: pose.time, centre: [w / 2, h / 2], scale };
}

// ---- the two-angle knee ----------------------------------------------------------------------

/** The first sample index of the ankle's trail at `pose` (the last TRAIL_S seconds). */
function trailStart(prep, pose) {
  return locate(prep.t, pose.time - TRAIL_S)[0];
}

/**
 * Stroke the ankle's recent path, from sample `k0` to the pose's sample and then the pose itself,
 * fading out towards its start; `point(k)` maps a sample to screen coordinates.
 */
function strokeTrail(ctx, k0, pose, point, end, rgb, width) {
  const k1 = pose.k;
  const pieces = 12;
  const span = Math.max(1, k1 - k0);
  for (let piece = 0; piece < pieces; piece += 1) {
    const a = k0 + Math.floor((piece * span) / pieces);
    const b = piece === pieces - 1 ? k1 : k0 + Math.floor(((piece + 1) * span) / pieces);
    if (b <= a && piece < pieces - 1) continue;
    ctx.strokeStyle = `rgba(${rgb}, ${(0.08 + (0.62 * (piece + 1)) / pieces).toFixed(3)})`;
    ctx.lineWidth = width;
    ctx.lineJoin = "round";
    ctx.beginPath();
    ctx.moveTo(...point(a));
    for (let k = a + 1; k <= b; k += 1) ctx.lineTo(...point(k));
    if (piece === pieces - 1) ctx.lineTo(...end);
    ctx.stroke();
  }
}

/** The world axes from the origin, `length` long: X red (posterior-anterior), Y green
 * (medial-lateral), Z blue (inferior-superior), labelled; `line(a, b, colour, width)` and
 * `project(p)` are the view's. */
function drawAxes(ctx, line, project, length) {
  const axes = [[[length, 0, 0], "#d62728", "X"], [[0, length, 0], "#2ca02c", "Y"], [[0, 0, length], "#1f4fd6", "Z"]];
  ctx.font = "bold 12px system-ui, sans-serif";
  for (const [end, colour, label] of axes) {
    line([0, 0, 0], end, colour, 2.5);
    const [lx, ly] = project(end.map((v) => v * 1.12));
    ctx.fillStyle = colour;
    ctx.fillText(label, lx - 4, ly + 4);
  }
}

/** A light reference grid on the whole canvas, lines `step` px apart through (ox, oy). */
function drawGrid(ctx, w, h, ox, oy, step) {
  ctx.strokeStyle = "#eef0f3";
  ctx.lineWidth = 1;
  for (let x = ox % step; x < w; x += step) {
    ctx.beginPath(); ctx.moveTo(x, 0); ctx.lineTo(x, h); ctx.stroke();
  }
  for (let y = oy % step; y < h; y += step) {
    ctx.beginPath(); ctx.moveTo(0, y); ctx.lineTo(w, y); ctx.stroke();
  }
}

/** The two-angle knee seen from the side (the X-Z projection), with a top view (X-Y) inset. */
function drawSpherical2D(canvas, prep, pose) {
  const { ctx, w, h } = fitCanvas(canvas);
  const reach = Math.max(prep.length, prep.thigh);
  const scale = (Math.min(w, h) * 0.42) / reach;
  const ox = w * 0.56;
  const oy = h * 0.36;
  const toScreen = ([x, z]) => [ox + scale * x, oy - scale * z];

  drawGrid(ctx, w, h, ox, oy, 0.1 * scale);
  const body = context(prep);
  const [sx, sy] = toScreen([-prep.thigh - 0.04, -0.035]);
  ctx.fillStyle = "#d9dde3";
  ctx.fillRect(sx, sy, scale * (prep.thigh - 0.02), scale * 0.05);
  ctx.fillRect(sx, sy, scale * 0.04, scale * prep.length * 0.95);
  for (const [a, b] of body.lines) strokeSegment(ctx, toScreen(a), toScreen(b), "#c3c8d0", 0.06 * scale);

  // the vertical through the knee and the circle the ankle can reach (the sphere's outline)
  strokeSegment(ctx, toScreen([0, 0]), toScreen([0, -1.08 * prep.length]), "#9aa3ad", 1, [4, 4]);
  ctx.strokeStyle = GUIDE;
  ctx.lineWidth = 1;
  ctx.beginPath();
  ctx.arc(ox, oy, scale * prep.length, 0, Math.PI);
  ctx.stroke();

  const L = prep.length;
  const ankle = toScreen([pose.ankle[0], pose.ankle[2]]);
  strokeTrail(ctx, trailStart(prep, pose), pose, (k) => toScreen([L * prep.ex[k], L * prep.ez[k]]),
    ankle, "123, 63, 160", 1.6);
  const knee = toScreen([0, 0]);
  strokeSegment(ctx, knee, ankle, SEGMENT_COLOURS[0], Math.max(4, 0.035 * scale));
  dot(ctx, toScreen([pose.com[0], pose.com[2]]), 3.5, "#1d232b", null);
  dot(ctx, knee, 6, "#ffffff", "#1d232b");
  dot(ctx, ankle, 4, "#ffffff", "#1d232b");

  // the top view: anterior to the right, lateral up, the ankle's reach as the outer circle
  const r = Math.min(54, 0.16 * Math.min(w, h));
  const [cx, cy] = [w - r - 10, r + 10];
  const top = ([x, y]) => [cx + (r * x) / L, cy - (r * y) / L];
  ctx.fillStyle = "rgba(255, 255, 255, 0.9)";
  ctx.strokeStyle = "#c3c8d0";
  ctx.lineWidth = 1;
  ctx.beginPath();
  ctx.arc(cx, cy, r, 0, 2 * Math.PI);
  ctx.fill();
  ctx.stroke();
  strokeSegment(ctx, [cx - r, cy], [cx + r, cy], GUIDE, 1);
  strokeSegment(ctx, [cx, cy - r], [cx, cy + r], GUIDE, 1);
  const topAnkle = top([pose.ankle[0], pose.ankle[1]]);
  strokeTrail(ctx, trailStart(prep, pose), pose, (k) => top([L * prep.ex[k], L * prep.ey[k]]),
    topAnkle, "123, 63, 160", 1.2);
  strokeSegment(ctx, [cx, cy], topAnkle, SEGMENT_COLOURS[0], 3);
  dot(ctx, [cx, cy], 3, "#ffffff", "#1d232b");
  ctx.fillStyle = "#6b7480";
  ctx.font = "11px system-ui, sans-serif";
  ctx.fillText("from above", cx - r, cy + r + 13);

  ctx.fillStyle = "#1d232b";
  ctx.font = "13px system-ui, sans-serif";
  ctx.fillText(`t = ${pose.time.toFixed(3)} s`, 10, 18);
  prep.joints.forEach((joint, i) => {
    const q = pose.q[i];
    const wrapped = ((((q + 180) % 360) + 360) % 360) - 180; // phi counts turns
    const extra = Math.abs(q) > 180 ? ` (${wrapped.toFixed(1)}°)` : "";
    ctx.fillText(`${joint} ${q.toFixed(1)}°${extra}`, 10, 36 + 16 * i);
  });
  return { time: pose.time, origin: [ox, oy], scale, knee, ankle, ankle_m: pose.ankle };
}

/** Points of a closed curve on the sphere of radius `radius` about the knee. */
function sphereCurve(point, steps = 48) {
  const out = [];
  for (let i = 0; i <= steps; i += 1) out.push(point((2 * Math.PI * i) / steps));
  return out;
}

/** The two-angle knee in 3D: the shank along e, the ankle's trail, the vertical and a sphere guide. */
function drawSpherical3D(canvas, prep, pose, view) {
  const { ctx, w, h } = fitCanvas(canvas);
  const L = prep.length;
  const reach = Math.max(L, prep.thigh);
  const scale = (Math.min(w, h) * 0.36) / reach;
  const centre = [w / 2, h / 2];
  const project = (p) => {
    const [right, , up] = rotate(p, view.yaw, view.pitch, view.roll);
    return [centre[0] + scale * right, centre[1] - scale * up];
  };
  const line = (a, b, colour, width, dash = []) => strokeSegment(ctx, project(a), project(b), colour, width, dash);
  const polyline = (points, colour, width, dash = []) => {
    ctx.save();
    ctx.strokeStyle = colour;
    ctx.lineWidth = width;
    ctx.setLineDash(dash);
    ctx.beginPath();
    points.forEach((p, i) => (i === 0 ? ctx.moveTo(...project(p)) : ctx.lineTo(...project(p))));
    ctx.stroke();
    ctx.restore();
  };
  const floor = -L * 1.05;
  for (let i = -4; i <= 4; i += 1) {
    const s = (i / 4) * reach;
    line([s, -reach, floor], [s, reach, floor], "#e3e6ea", 1);
    line([-reach, s, floor], [reach, s, floor], "#e3e6ea", 1);
  }

  // the sphere the ankle moves on (lower half: the parallels at 30, 60, 90 deg from the
  // downward vertical and the sagittal and frontal meridians), and the vertical through the knee
  for (const polar of [30, 60, 90]) {
    const a = (polar * Math.PI) / 180;
    polyline(sphereCurve((b) => [L * Math.sin(a) * Math.cos(b), L * Math.sin(a) * Math.sin(b), -L * Math.cos(a)]),
      GUIDE, 1);
  }
  for (const azimuth of [0, 90]) {
    const b = (azimuth * Math.PI) / 180;
    const half = [];
    for (let i = 0; i <= 24; i += 1) {
      const a = -Math.PI / 2 + (Math.PI * i) / 24;
      half.push([L * Math.sin(a) * Math.cos(b), L * Math.sin(a) * Math.sin(b), -L * Math.cos(a)]);
    }
    polyline(half, GUIDE, 1);
  }
  line([0, 0, 0], [0, 0, floor], "#9aa3ad", 1.2, [5, 4]);
  // the cone of the current polar angle: the ankle's circle at this theta, and the drop to it
  const th = pose.thetaRad;
  polyline(sphereCurve((b) => [L * Math.sin(th) * Math.cos(b), L * Math.sin(th) * Math.sin(b), -L * Math.cos(th)]),
    "rgba(53, 102, 176, 0.35)", 1, [3, 3]);
  line([0, 0, pose.ankle[2]], pose.ankle, "rgba(53, 102, 176, 0.35)", 1, [3, 3]);

  drawAxes(ctx, line, project, 0.45 * reach);

  const to3 = ([x, y]) => [x, 0, y];
  for (const [a, b] of context(prep).lines) line(to3(a), to3(b), "#c3c8d0", 5);
  const ankle = project(pose.ankle);
  ctx.setLineDash([]);
  strokeTrail(ctx, trailStart(prep, pose), pose, (k) => project([L * prep.ex[k], L * prep.ey[k], L * prep.ez[k]]),
    ankle, "123, 63, 160", 1.6);
  const knee = project([0, 0, 0]);
  const com = project(pose.com);
  strokeSegment(ctx, knee, ankle, SEGMENT_COLOURS[0], 6);
  dot(ctx, com, 3.5, "#1d232b", null);
  dot(ctx, knee, 4.5, "#ffffff", "#1d232b");
  dot(ctx, ankle, 4.5, "#ffffff", "#1d232b");
  ctx.fillStyle = "#1d232b";
  ctx.font = "12px system-ui, sans-serif";
  ctx.fillText(`yaw ${view.yaw}°  pitch ${view.pitch}°  roll ${view.roll}°`, 10, h - 10);
  return { time: pose.time, centre, scale, knee, com, ankle, ankle_m: pose.ankle, axis: pose.e };
}
