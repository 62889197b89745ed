// The console page's elements: found by id, and their text or a property set only when it
// changes (the status bar is fed 50 times a second; the same value set again may restyle).

/** The page's element with this id. */
export const $ = (id) => document.getElementById(id);

const shown = new Map(); // element id → the text show() last set on it

/** Set an element's text only when it changes. */
export function show(id, text) {
  if (shown.get(id) === text) return;
  shown.set(id, text);
  $(id).textContent = text;
}

/** Set a property only when it changes (the same value set again may still restyle). */
export function setOnce(element, property, value) {
  if (element[property] !== value) element[property] = value;
}
