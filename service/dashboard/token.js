// The token panel: shown when the service refuses the token (401); the token is kept in this
// browser (api.js).

import { forgetToken, onUnauthorized, saveToken, storedToken } from "./api.js";
import { $ } from "./dom.js";

let awaiting = false;

function askForToken() {
  if (storedToken()) {
    $("token-message").textContent = "The saved token was refused: enter the service's token.";
    $("token-message").hidden = false;
  }
  if (!awaiting) {
    awaiting = true;
    $("token-panel").hidden = false;
    $("token-input").focus();
  }
}

function updateForgetButton() {
  $("token-forget").hidden = !storedToken();
}

/** Wire the panel and the "Forget token" button; `changed()` runs after either changed the
 * token (to show the page again with it). */
export function setUpToken(changed) {
  onUnauthorized(askForToken);
  $("token-form").addEventListener("submit", (event) => {
    event.preventDefault();
    const value = $("token-input").value.trim();
    if (!value) return;
    saveToken(value);
    $("token-input").value = "";
    $("token-message").hidden = true;
    $("token-panel").hidden = true;
    awaiting = false;
    updateForgetButton();
    changed();
  });
  $("token-forget").addEventListener("click", () => {
    forgetToken();
    updateForgetButton();
    changed();
  });
  updateForgetButton();
}
