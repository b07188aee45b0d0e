// The parameter panel: fields grouped like the course GUI's forms, each bound to one dotted key
// of the scenario (data-key="joints.knee.passive.c"), so that an API error naming that key is
// shown next to its field.
//
// Values: an empty field leaves its key out of the scenario (the schema's default, or the
// passive preset's value, applies); a number is sent as a number; anything else is sent as typed
// so that the server's message says what is allowed.

const PASSIVE_FIELDS = [
  // the course GUI's order: Damping k1 k2 phi1 k3 k4 phi2
  ["c", "Damping c", "N m s/rad"],
  ["k1", "k1", "N m: lower-limit (extension) amplitude"],
  ["k2", "k2", "1/rad (1/deg with exponent in deg): lower-limit rate"],
  ["phi1_deg", "phi1 (deg)", "lower limit"],
  ["k3", "k3", "N m: upper-limit (flexion) amplitude"],
  ["k4", "k4", "1/rad (1/deg with exponent in deg): upper-limit rate"],
  ["phi2_deg", "phi2 (deg)", "upper limit"],
];

// the two-angle knee (knee-spherical): damping on both angle rates and a cone limit on theta
// (the upper-limit terms k3, k4, phi2; theta has no lower limit), no joint torques
const SPHERICAL_PASSIVE_FIELDS = {
  theta: [
    ["c", "Damping c", "N m s/rad, on the polar angle's rate"],
    ["k3", "k3", "N m: cone-limit amplitude"],
    ["k4", "k4", "1/rad (1/deg with exponent in deg): cone-limit rate"],
    ["phi2_deg", "Cone (deg)", "the cone limit: theta from the downward vertical"],
  ],
  phi: [["c", "Damping c", "N m s/rad, on the axis's azimuthal speed (c sin²θ φ̇)"]],
};

const SPHERICAL_INITIAL_TITLES = {
  theta_deg: "polar angle of the shank from the downward vertical",
  phi_deg: "azimuth about the vertical: 0 = anterior, 90 = lateral",
  theta_vel_deg_s: "initial polar speed",
  phi_vel_deg_s: "initial azimuthal speed",
};

const PD_FIELDS = [
  ["kp", "Kp", "N m/rad"],
  ["kd", "Kd", "N m s/rad"],
  ["offset_deg", "Offset (deg)", "target = offset + amplitude sin(2 pi f t + phase)"],
  ["amplitude_deg", "Amplitude (deg)", "target amplitude"],
  ["frequency_hz", "Frequency (Hz)", "target frequency"],
  ["phase_deg", "Phase (deg)", "target phase at t = 0"],
  ["torque_limit_n_m", "Limit (N m)", "torque saturation; empty = no limit"],
];

const STIMULATION_FIELDS = [
  ["amplitude", "Amplitude s", "normalized stimulus 0..1"],
  ["onset_s", "Onset (s)", "start of stimulation"],
  ["rise_s", "Rise (s)", "ramp-up time (ramp, trapezoid)"],
  ["plateau_s", "Plateau (s)", "plateau time (trapezoid)"],
  ["fall_s", "Fall (s)", "ramp-down time (trapezoid)"],
  ["target_deg", "PID target (deg)", "pid profile: joint angle to hold"],
  ["kp", "PID kp", "1/rad"],
  ["ki", "PID ki", "1/(rad s)"],
  ["kd", "PID kd", "s/rad"],
];

// the stimulus profiles the page offers (csv needs a file on the server); "none" first, so that
// a muscle without a stimulation table shows it
const STIMULATION_PROFILES = ["none", "step", "ramp", "trapezoid", "pid"];

// limbsim.model.muscles: MODELS, ARM_KINDS, RECRUITMENT_KINDS (the browser test checks them)
export const MUSCLE_MODELS = ["course", "degroote-2016", "degroote-fregly-2016"];
// and the published moment-arm curves (ARM_PRESETS; the page edits no coefficient list)
const MOMENT_ARMS = ["constant", "geyer", "delp-1990-vasti", "delp-1990-rectus-femoris",
  "delp-1990-biceps-femoris", "holzbaur-2005-biceps", "holzbaur-2005-triceps"];
const RECRUITMENTS = ["tanh", "linear"];
// limbsim.physics.terms.muscle.TENDON_KINDS (an elastic one needs a De Groote model)
const TENDONS = ["rigid", "degroote-2016", "degroote-fregly-2016"];

const MUSCLE_NUMBER_FIELDS = [
  ["fmax_n", "Fmax (N)", "maximum isometric force (course 1800 N)"],
  ["optimal_fiber_length_m", "l_opt (m)", "optimal fiber length"],
  ["optimal_angle_deg", "Optimum (deg)", "joint angle where the fiber is at l_opt"],
  ["moment_arm_m", "Moment arm (m)", "r0; empty = the moment-arm model's default (0.04 m constant)"],
  ["initial_activation", "a(0)", "activation at t = 0, 0 to 1"],
  ["tendon_slack_length_m", "l_Ts (m)", "tendon slack length (elastic tendon; default 0.136 m)"],
  ["fiber_damping", "Fiber damping", "beta, Fmax per v_max; empty = 0.1 elastic, 0 rigid"],
  ["fv_curvature", "f_V curvature", "K of the concentric hyperbola (course model, 2.5)"],
  ["t_rise_s", "t_r (s)", "activation time constant; empty = the model's"],
  ["t_fall_s", "t_f (s)", "deactivation time constant; empty = the model's"],
];

const SIMULATION_FIELDS = [
  ["duration_s", "Duration (s)", "simulated time"],
  ["dt_s", "dt (s)", "fixed step (rk4, semi-implicit-euler) or output interval"],
  ["save_every", "Save every", "keep every k-th step"],
];

/** Read the value at a dotted key of a nested object (undefined when absent). */
export function getPath(obj, key) {
  return key.split(".").reduce((node, part) => (node == null ? undefined : node[part]), obj);
}

/** Set (value !== undefined) or delete the value at a dotted key, creating tables as needed. */
export function setPath(obj, key, value) {
  const parts = key.split(".");
  let node = obj;
  for (const part of parts.slice(0, -1)) {
    if (typeof node[part] !== "object" || node[part] === null) node[part] = {};
    node = node[part];
  }
  const last = parts[parts.length - 1];
  if (value === undefined) delete node[last];
  else node[last] = value;
}

function titleCase(word) {
  return word.charAt(0).toUpperCase() + word.slice(1);
}

function el(tag, attrs = {}, children = []) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "text") node.textContent = v;
    else node.setAttribute(k, v);
  }
  for (const child of children) node.appendChild(child);
  return node;
}

function numberField(key, label, title) {
  const input = el("input", { type: "text", inputmode: "decimal", "data-key": key, id: `f-${key}`,
    spellcheck: "false", title });
  return el("label", { class: "field", for: `f-${key}` }, [
    el("span", { text: label }), input, el("small", { class: "error", "data-error-for": key })]);
}

function textField(key, label, title) {
  const input = el("input", { type: "text", "data-key": key, id: `f-${key}`, spellcheck: "false", title });
  return el("label", { class: "field", for: `f-${key}` }, [
    el("span", { text: label }), input, el("small", { class: "error", "data-error-for": key })]);
}

/** A select of `options`: values, or [value, text] pairs; `numeric` sends the value as a number. */
function selectField(key, label, options, title, { numeric = false } = {}) {
  const select = el("select", { "data-key": key, id: `f-${key}`, title });
  if (numeric) select.dataset.number = "true";
  for (const opt of options) {
    const [value, text] = Array.isArray(opt) ? opt : [opt, opt];
    select.appendChild(el("option", { value: String(value), text }));
  }
  return el("label", { class: "field", for: `f-${key}` }, [
    el("span", { text: label }), select, el("small", { class: "error", "data-error-for": key })]);
}

function group(title, fields, { active = false, note = "", columns = 4 } = {}) {
  const legend = el("legend", { text: title });
  if (active) legend.appendChild(el("span", { class: "badge", text: "active test" }));
  const box = el("fieldset", { class: active ? "group active-group" : "group" }, [legend]);
  if (note) box.appendChild(el("p", { class: "note", text: note }));
  const grid = el("div", { class: "grid" }, fields);
  grid.style.gridTemplateColumns = `repeat(${columns}, minmax(0, 1fr))`;
  box.appendChild(grid);
  return box;
}

/** The two-angle knee's panel: anthropometry, passive moments, initial state, simulation. */
function buildSphericalForm(form, joints) {
  for (const joint of joints) {
    const base = `joints.${joint}.passive`;
    const fields = SPHERICAL_PASSIVE_FIELDS[joint].map(([k, label, title]) => numberField(`${base}.${k}`, label, title));
    if (joint === "theta") {
      fields.push(selectField(`${base}.exponent_unit`, "Exponent in", ["rad", "deg"],
        "unit of the angle in the cone limit's exponent"));
    }
    form.appendChild(group(`${joint === "theta" ? "θ" : "φ"} (${joint}) passive`, fields));
  }
  const initial = [];
  for (const suffix of ["deg", "vel_deg_s"]) {
    for (const joint of joints) {
      const key = `${joint}_${suffix}`;
      initial.push(numberField(`initial.${key}`, `${joint} (${suffix === "deg" ? "deg" : "deg/s"})`,
        SPHERICAL_INITIAL_TITLES[key] || ""));
    }
  }
  initial.push(numberField("initial.spin_deg_s", "spin (deg/s)",
    "rigid shank's rotation about its own axis (0 with the course table)"));
  form.appendChild(group("Initial angles and speeds", initial, { columns: 2,
    note: "e = (sin θ cos φ, sin θ sin φ, −cos θ): x anterior, y lateral, z up" }));
}

/**
 * Build the panel for `model` ("knee", "arm", "leg" or "knee-spherical") with its `joints`.
 * `choices` holds the API's segment_tables and integrators.
 */
export function buildForm(form, model, joints, choices) {
  form.replaceChildren();
  form.appendChild(group("Anthropometry", [
    numberField("subject.mass_kg", "BW (kg)", "body mass, 10 to 250 kg"),
    numberField("subject.height_m", "BH (m)", "body height in metres, 0.5 to 2.5 m"),
    selectField("subject.segments", "Table", choices.segment_tables, "anthropometric table"),
    selectField("subject.sex", "Sex", ["unspecified", "male", "female"], "de Leva tables only"),
    numberField("environment.gravity_m_s2", "g (m/s²)", "gravitational acceleration, 0 to 30"),
    ...(model === "knee" ? [numberField("environment.thigh_deg", "thigh (deg)",
      "the thigh's angle above the horizontal, -60 to 60 (the shank hangs at 90 + it)")] : []),
  ]));
  if (model === "knee-spherical") {
    buildSphericalForm(form, joints);
    form.appendChild(simulationGroup(choices));
    return;
  }
  for (const joint of joints) {
    const base = `joints.${joint}.passive`;
    const fields = PASSIVE_FIELDS.map(([k, label, title]) => numberField(`${base}.${k}`, label, title));
    fields.push(selectField(`${base}.exponent_unit`, "Exponent in", ["rad", "deg"],
      "unit of the angle in the exponents (the course arm program used deg)"));
    form.appendChild(group(`${titleCase(joint)} parameters (passive)`, fields));
  }
  const initial = [];
  for (const joint of joints) {
    initial.push(numberField(`initial.${joint}_deg`, `${titleCase(joint)} (deg)`,
      model === "knee" ? "knee flexion: 0 = shank horizontal, 90 = hanging" : "flexion positive"));
  }
  for (const joint of joints) {
    initial.push(numberField(`initial.${joint}_vel_deg_s`, `${titleCase(joint)} (deg/s)`,
      "initial speed"));
  }
  form.appendChild(group("Initial angles and speeds", initial,
    { columns: Math.max(2, joints.length) }));
  if (model !== "knee") {
    for (const joint of joints) {
      form.appendChild(group(`${titleCase(joint)} PD target and gains`, PD_FIELDS.map(
        ([k, label, title]) => numberField(`joints.${joint}.active.${k}`, label, title)),
      { active: true }));
    }
  }
  form.appendChild(el("div", { id: "muscle-list", class: "muscle-list" }));
  form.appendChild(simulationGroup(choices));
}

function simulationGroup(choices) {
  const sim = SIMULATION_FIELDS.map(([k, label, title]) => numberField(`simulation.${k}`, label, title));
  sim.splice(2, 0, selectField("simulation.integrator", "Integrator", choices.integrators,
    "rk4 and semi-implicit-euler are fixed-step; the others adaptive"));
  return group("Simulation", sim);
}

/**
 * Fill the form's muscle list with one group per muscle of `muscles` (the scenario's
 * [[muscles]]: each muscle's main fields and its [muscles.stimulation]), each with a "Remove"
 * button (data-action="remove-muscle", data-index), and an "Add muscle" button
 * (data-action="add-muscle"). `joints`: the model's joints. The caller fills the values (fillForm).
 */
export function buildMuscleList(form, muscles, joints) {
  const list = form.querySelector("#muscle-list");
  if (!list) return;
  list.replaceChildren();
  (muscles || []).forEach((muscle, k) => {
    const base = `muscles.${k}`;
    const fields = [
      textField(`${base}.name`, "Name", "letters, digits and _: names the muscle's columns"),
      selectField(`${base}.joint`, "Joint", joints, "the joint the muscle spans"),
      selectField(`${base}.direction`, "Acts as", [[-1, "extensor (−1)"], [1, "flexor (+1)"]],
        "sign of the muscle's joint moment", { numeric: true }),
      selectField(`${base}.model`, "Model", MUSCLE_MODELS,
        "musculotendon model: the course's, De Groote 2016, or with OpenSim's constants"),
      selectField(`${base}.moment_arm`, "Moment arm", MOMENT_ARMS,
        "constant, Geyer's r(q) or a published curve (leave r0 empty)"),
      selectField(`${base}.recruitment`, "Recruitment", RECRUITMENTS, "stimulus -> recruitment curve"),
      selectField(`${base}.tendon`, "Tendon", TENDONS,
        "rigid, or elastic (De Groote 2016 published or OpenSim's curve; a De Groote model)"),
      ...MUSCLE_NUMBER_FIELDS.map(([key, label, title]) => numberField(`${base}.${key}`, label, title)),
    ];
    const box = group(`Muscle ${k + 1}: ${muscle.name || "(unnamed)"}`, fields, { active: true, columns: 3 });
    box.classList.add("muscle");
    box.dataset.index = String(k);
    const remove = el("button", { type: "button", class: "remove-muscle", "data-action": "remove-muscle",
      "data-index": String(k), title: "remove this muscle and its channel", text: "Remove" });
    box.querySelector("legend").appendChild(remove);
    const stim = [selectField(`${base}.stimulation.profile`, "Profile", STIMULATION_PROFILES,
      "stimulus profile s(t) of this muscle's channel")];
    for (const [key, label, title] of STIMULATION_FIELDS) stim.push(numberField(`${base}.stimulation.${key}`, label, title));
    box.appendChild(el("p", { class: "note", text: "Stimulation: s -> recruitment u -> activation a -> F = a Fmax fL fV" }));
    const grid = el("div", { class: "grid" }, stim);
    grid.style.gridTemplateColumns = "repeat(4, minmax(0, 1fr))";
    box.appendChild(grid);
    list.appendChild(box);
  });
  const add = el("button", { type: "button", id: "add-muscle", "data-action": "add-muscle",
    title: "a new muscle on a joint of this model, with its own stimulation channel", text: "Add muscle" });
  const count = (muscles || []).length;
  list.appendChild(el("p", { class: "note muscle-actions" }, [add, document.createTextNode(
    count ? ` ${count} muscle${count > 1 ? "s" : ""}, each on its own channel`
      : " no muscles: the active test runs without stimulation")]));
}

/** True for keys of the active-test groups (PD tables, muscles and their stimulation). */
export function isActiveKey(key) {
  return key.startsWith("muscles.") || key.startsWith("muscle.") || key.startsWith("stimulation.")
    || key.includes(".active.");
}

/** Show the values of `scenario` in the form's fields (absent keys as empty fields). */
export function fillForm(form, scenario) {
  for (const input of form.querySelectorAll("[data-key]")) {
    const value = getPath(scenario, input.dataset.key);
    if (input.tagName === "SELECT") {
      if (value === undefined) {
        input.selectedIndex = 0;
        continue;
      }
      const text = String(value);
      if (![...input.options].some((opt) => opt.value === text)) {
        input.appendChild(el("option", { value: text, text }));
      }
      input.value = text;
    } else {
      input.value = value === undefined || value === null ? "" : formatNumber(value);
    }
  }
}

function formatNumber(value) {
  if (typeof value !== "number") return String(value);
  // six significant digits on screen; the scenario keeps full precision until the field is edited
  return Number.isInteger(value) ? String(value) : String(Number(value.toPrecision(6)));
}

/** The scenario value of one field: undefined (empty), a number, or the text as typed. */
export function fieldValue(input) {
  if (input.tagName === "SELECT") return input.dataset.number ? Number(input.value) : input.value;
  const text = input.value.trim();
  if (text === "") return undefined;
  const number = Number(text);
  return Number.isFinite(number) ? number : text;
}

/** Remove every error message. */
export function clearErrors(form) {
  for (const label of form.querySelectorAll(".field.invalid")) label.classList.remove("invalid");
  for (const small of form.querySelectorAll("small.error")) small.textContent = "";
}

/**
 * Show an API error next to its field. Returns false when no field has the key (the caller
 * shows the message elsewhere). A key of a whole table (joints.knee.passive) marks its first field.
 */
export function showError(form, detail) {
  clearErrors(form);
  const key = detail.field || "";
  let input = form.querySelector(`[data-key="${CSS.escape(key)}"]`);
  if (!input && key) input = form.querySelector(`[data-key^="${CSS.escape(key)}."]`);
  if (!input) return false;
  const label = input.closest(".field");
  label.classList.add("invalid");
  label.querySelector("small.error").textContent = detail.message;
  const fieldset = input.closest("fieldset");
  if (fieldset) fieldset.scrollIntoView({ block: "nearest" });
  return true;
}
