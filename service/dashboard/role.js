// Who the dashboard acts as, next to the token in the top bar: GET /v1/me's "NAME (role)", or
// "open service" when the service asks for no token (everyone an anonymous admin).

import { api } from "./api.js";
import { $ } from "./dom.js";

/** The top bar's text for GET /v1/me's answer `me` ({name, role, ...}). */
export const roleText = (me) => (me.name === null ? "open service" : `${me.name} (${me.role})`);

let asked = 0;

/** Ask the service who the token is and show it; hidden while unknown (no answer yet, a refused
 * token: the token panel asks for another, or a service from before GET /v1/me). */
export async function showRole() {
  const question = ++asked;
  const line = $("token-role");
  let me = null;
  try {
    me = await (await api("/v1/me", { cache: "no-store" })).json();
  } catch {
    me = null;
  }
  if (question !== asked) return; // the token changed meanwhile: the newer question answers
  line.textContent = me ? roleText(me) : "";
  line.hidden = !me;
}
