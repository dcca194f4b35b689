// Small DOM helpers: look-ups by id, element building, messages.

export const $ = (id) => document.getElementById(id);

/** A new element: `attrs` are attributes ("class", "text" and null/false/true handled),
 * `children` nodes or text. */
export function el(tag, attrs, ...children) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(attrs || {})) {
    if (value === undefined || value === null || value === false) continue;
    if (key === "class") node.className = value;
    else if (key === "text") node.textContent = value;
    else node.setAttribute(key, value === true ? "" : String(value));
  }
  for (const child of children) {
    if (child !== null && child !== undefined) {
      node.append(child instanceof Node ? child : document.createTextNode(String(child)));
    }
  }
  return node;
}

/** Show `text` in `node` (hidden when empty). */
export function setMessage(node, text) {
  node.textContent = text || "";
  node.hidden = !text;
}

/** The page's message line, above the views. */
export const globalMessage = (text) => setMessage($("global-message"), text);

/** Show the view `<div id="{name}-view" class="view">` and hide the others. */
export function showView(name) {
  for (const view of document.querySelectorAll("main > .view")) view.hidden = view.id !== `${name}-view`;
}
