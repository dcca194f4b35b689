// Downloads: a blob saved under a name, and an API answer fetched with the token (a link alone
// would not carry it).

import { api } from "./api.js";
import { el } from "./dom.js";
import { showError } from "./errors.js";

/** Save `blob` as the file `name`. */
export function download(name, blob) {
  const url = URL.createObjectURL(blob);
  const link = el("a", { href: url, download: name });
  document.body.append(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}

/** Make `link` (an <a href="/v1/…">) download its answer with the token as `name()`. */
export function downloadOnClick(link, name) {
  link.addEventListener("click", async (event) => {
    event.preventDefault();
    try {
      download(name(), await (await api(link.getAttribute("href"))).blob());
    } catch (error) {
      showError(error);
    }
  });
}
