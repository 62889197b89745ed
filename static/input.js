// Operator input: the Gamepad API (standard mapping), a keyboard fallback and touch.
// Each source yields {axes: {x, y, z, yaw, pitch, zoom, view_azimuth, view_elevation} in
// [-1, 1], deadman, estop}.

export const DEAD_ZONE = 0.1; // radial on the left stick, per axis elsewhere

/** Radial dead zone: inside it 0, outside it rescaled so the edge maps to 0. */
export function radial(x, y, zone = DEAD_ZONE) {
  const r = Math.hypot(x, y);
  if (r < zone) return [0, 0];
  const scale = Math.min(1, (r - zone) / (1 - zone)) / r;
  return [x * scale, y * scale];
}

function single(v, zone = DEAD_ZONE) {
  if (Math.abs(v) < zone) return 0;
  return Math.sign(v) * Math.min(1, (Math.abs(v) - zone) / (1 - zone));
}

const clamp = (v) => Math.max(-1, Math.min(1, v));
const pressed = (b) => !!b && (b.pressed || b.value > 0.5);

/**
 * Standard mapping: left stick = GR x/y (up = toward the structure, right = -y), triggers
 * (RT − LT) or right stick vertical = GR z, right stick horizontal = zoom correction j,
 * LB (button 4) held = deadman, B (button 1) = e-stop. RB (button 5) held turns the right
 * stick into the tool's aim: horizontal = yaw (right turns clockwise from above), vertical =
 * pitch (up tilts the tool up); z then comes from the triggers only, and no zoom. The D-pad
 * (buttons 12-15) corrects the viewpoint: right/left turn the camera to its right/left round
 * the tool (view_azimuth ±1), up/down raise/lower it (view_elevation ±1).
 */
export function readGamepad(pad) {
  const a = pad.axes, b = pad.buttons;
  const [lx, ly] = radial(a[0] || 0, a[1] || 0);
  const triggers = (b[7] ? b[7].value : 0) - (b[6] ? b[6].value : 0);
  const aim = pressed(b[5]);
  const rx = single(a[2] || 0), ry = single(a[3] || 0);
  const z = Math.abs(triggers) > DEAD_ZONE ? single(triggers) : (aim ? 0 : -ry);
  return {
    axes: {
      x: clamp(-ly), y: clamp(-lx), z: clamp(z),
      yaw: aim ? clamp(-rx) : 0, pitch: aim ? clamp(-ry) : 0, zoom: aim ? 0 : clamp(rx),
      view_azimuth: (pressed(b[15]) ? 1 : 0) - (pressed(b[14]) ? 1 : 0),
      view_elevation: (pressed(b[12]) ? 1 : 0) - (pressed(b[13]) ? 1 : 0),
    },
    deadman: pressed(b[4]),
    estop: pressed(b[1]),
  };
}

/** Keyboard: W/S x, A/D y, E/Q z, J/L yaw, I/K pitch, arrows left/right zoom, U/O viewpoint
 * azimuth (O: the camera to its right round the tool), arrows up/down viewpoint elevation,
 * Shift deadman, Space e-stop. */
export function readKeyboard(keys) {
  const k = (code) => (keys.has(code) ? 1 : 0);
  return {
    axes: {
      x: k("KeyW") - k("KeyS"),
      y: k("KeyA") - k("KeyD"),
      z: k("KeyE") - k("KeyQ"),
      yaw: k("KeyJ") - k("KeyL"),
      pitch: k("KeyI") - k("KeyK"),
      zoom: k("ArrowRight") - k("ArrowLeft"),
      view_azimuth: k("KeyO") - k("KeyU"),
      view_elevation: k("ArrowUp") - k("ArrowDown"),
    },
    deadman: keys.has("ShiftLeft") || keys.has("ShiftRight"),
    estop: keys.has("Space"),
  };
}

/** The first connected gamepad, or null (empty until a button is pressed on it). */
export function firstGamepad() {
  const pads = navigator.getGamepads ? navigator.getGamepads() : [];
  for (const pad of pads) if (pad && pad.connected) return pad;
  return null;
}

/** Combine sources: the largest deflection per axis wins; any deadman or e-stop counts. */
export function combine(...sources) {
  const out = {
    axes: { x: 0, y: 0, z: 0, yaw: 0, pitch: 0, zoom: 0, view_azimuth: 0, view_elevation: 0 },
    deadman: false, estop: false,
  };
  for (const s of sources) {
    if (!s) continue;
    for (const name of Object.keys(out.axes)) {
      const value = s.axes[name] || 0; // a source without the viewpoint axes counts as 0
      if (Math.abs(value) > Math.abs(out.axes[name])) out.axes[name] = value;
    }
    out.deadman ||= s.deadman;
    out.estop ||= s.estop;
  }
  return out;
}
