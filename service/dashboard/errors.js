// Errors of the API shown on the page's message line.

import { isStatus } from "./api.js";
import { globalMessage } from "./dom.js";

/** Show `error` on the message line (not a 401: the token form says it). */
export function showError(error) {
  if (isStatus(error, 401)) return;
  globalMessage(`Error: ${error.message}`);
}
