// Who teaches the population (#population, an admin's only): every operator with a checkbox
// "in population" that keeps their memories in or out of the tools' population memories
// (PATCH /api/operators/{name}); the population is rebuilt with or without them at the
// builder's next turn. What came of a change, or why it failed, goes through notices.js.

import { $ } from "/static/dom.js";
import { notice } from "/static/notices.js";
import { api, failure } from "/static/rest.js";

/** The operators' "in population" checkboxes, shown to an admin. */
export class PopulationPanel {
  constructor() {
    this.section = $("population");
    this.list = $("population-operators");
    this.generation = 0; // counts start() and stop(): a listing read for an earlier login is dropped
  }

  /** A console started for ``me`` ({name, role}): an admin sees and may change the list. */
  async start(me) {
    const generation = ++this.generation;
    this.list.replaceChildren();
    this.section.hidden = me.role !== "admin";
    if (this.section.hidden) return;
    const answer = await api("GET", "/api/operators");
    if (generation !== this.generation) return;
    if (!answer.ok || !Array.isArray(answer.data)) {
      notice(`could not list the operators: ${failure(answer)}`, "alert");
      return;
    }
    this.list.replaceChildren(...answer.data.map((operator) => this.row(operator)));
  }

  /** The console ended (a logout, the session's end): the list is hidden and forgotten. */
  stop() {
    this.generation += 1;
    this.section.hidden = true;
    this.list.replaceChildren();
  }

  /** One operator's line: the checkbox, labelled with their name and role. */
  row(operator) {
    const item = document.createElement("li");
    const label = document.createElement("label");
    const box = document.createElement("input");
    box.type = "checkbox";
    box.checked = operator.in_population;
    box.addEventListener("change", () => this.include(operator.name, box));
    const name = document.createElement("b");
    name.textContent = operator.name;
    const role = document.createElement("span");
    role.className = "hint";
    role.textContent = operator.role;
    label.append(box, " ", name, " in population");
    item.append(label, " ", role);
    return item;
  }

  /** Keep ``name``'s memories in the population or out of it, as ``box`` now says. */
  async include(name, box) {
    const wanted = box.checked;
    box.disabled = true; // one change at a time per operator
    const answer = await api("PATCH", `/api/operators/${encodeURIComponent(name)}`, { in_population: wanted });
    box.disabled = false;
    if (!answer.ok || !answer.data || typeof answer.data.in_population !== "boolean") {
      box.checked = !wanted;
      notice(`could not ${wanted ? "add" : "remove"} ${name} ${wanted ? "to" : "from"} the population: `
        + failure(answer), "alert");
      return;
    }
    box.checked = answer.data.in_population;
    notice(answer.data.in_population
      ? `${name}'s memories teach the population again (from its next rebuild)`
      : `${name}'s memories no longer teach the population (from its next rebuild)`);
  }
}
