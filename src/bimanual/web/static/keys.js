// Keyboard shortcuts, as viewers have them, and their help overlay ("?" shows it, Esc or "?"
// hides it). No shortcut acts while the user types: in a text field, a select or an editable
// element (a checkbox or a button keeps its own space key).
const $ = (id) => document.getElementById(id);

// True when a key pressed in el belongs to el (typing, choosing, a checkbox's space).
export function isTyping(el) {
  if (!el || !el.tagName) return false;
  if (el.isContentEditable || el.tagName === "TEXTAREA" || el.tagName === "SELECT") return true;
  return el.tagName === "INPUT" && el.type !== "range";
}

// shortcuts: [[key label, what it does, key values (KeyboardEvent.key), action]]; rows
// without an action are listed only (keys handled elsewhere, e.g. the device's).
export function installShortcuts(shortcuts) {
  const overlay = $("help");
  overlay.querySelector("tbody").innerHTML = shortcuts
    .map(([label, what]) => `<tr><th><kbd>${label}</kbd></th><td>${what}</td></tr>`).join("");
  const show = (on) => { overlay.hidden = !on; };
  window.toggleHelp = () => show(overlay.hidden);
  $("btn-help").onclick = (e) => { e.currentTarget.blur(); show(overlay.hidden); };
  overlay.querySelector(".close").onclick = () => show(false);
  window.addEventListener("keydown", (e) => {
    if (e.ctrlKey || e.metaKey || e.altKey || isTyping(e.target)) return;
    if (e.key === "Escape") { show(false); return; }
    if (e.key === "?") { e.preventDefault(); show(overlay.hidden); return; }
    const hit = shortcuts.find((s) => s[3] && s[2].includes(e.key));
    if (!hit) return;
    e.preventDefault();   // a focused button's own space click would act twice
    hit[3](e);
  });
}
