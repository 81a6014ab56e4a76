// Hints without a mouse: a `title` is only shown on hover, which a keyboard or a touch screen never does.
// Every element of the page with a hint (abbr, a table heading or cell, a button with a title) shows it in
// a small bubble on keyboard focus and on a tap, and is told to assistive technology (aria-describedby).
// Hint-bearing elements that cannot take focus are made focusable as they appear. The bubble never takes
// a click (pointer-events: none), so it hides nothing it covers.
import {h} from "./util.js";

const TARGETS = "abbr[title], th[title], td[title], [data-hint]";
const FOCUSABLE = "abbr[title], th[title], td[title]";

export function installHints(root = document.body) {
  const tip = h("div", {class: "hint-tip", role: "tooltip", id: "hint-tip", testid: "hint-tip", hidden: true});
  root.append(tip);
  let owner = null;

  const textOf = (el) => el.dataset.hint || el.getAttribute("title") || el.dataset.titleText || "";
  const show = (el) => {
    const text = textOf(el);
    if (!text) return;
    owner = el;
    tip.textContent = text;
    tip.hidden = false;
    el.setAttribute("aria-describedby", tip.id);
    const r = el.getBoundingClientRect();
    const width = Math.min(360, window.innerWidth - 16);
    tip.style.maxWidth = `${width}px`;
    tip.style.left = `${Math.max(8, Math.min(r.left + window.scrollX, window.scrollX + window.innerWidth - width - 8))}px`;
    tip.style.top = `${r.bottom + window.scrollY + 6}px`;
  };
  const hide = () => {
    if (owner) owner.removeAttribute("aria-describedby");
    owner = null;
    tip.hidden = true;
  };

  const markFocusable = (scope) => {
    for (const el of scope.querySelectorAll?.(FOCUSABLE) || []) {
      if (!el.hasAttribute("tabindex") && el.getAttribute("title")) el.setAttribute("tabindex", "0");
    }
  };
  markFocusable(document);
  new MutationObserver((changes) => {
    for (const change of changes) {
      for (const node of change.addedNodes) {
        if (node.nodeType !== 1) continue;
        if (node.matches(FOCUSABLE) && node.getAttribute("title") && !node.hasAttribute("tabindex")) node.setAttribute("tabindex", "0");
        markFocusable(node);
      }
    }
  }).observe(document.body, {childList: true, subtree: true});

  document.addEventListener("focusin", (e) => {
    const el = e.target.closest?.(`${TARGETS}, button[title], input[title], select[title]`);
    if (el && textOf(el)) show(el);
    else hide();
  });
  document.addEventListener("focusout", (e) => { if (e.target === owner) hide(); });
  // A tap (or click) on a hint that is not a control toggles its bubble.
  document.addEventListener("click", (e) => {
    const el = e.target.closest?.(TARGETS);
    if (el && !e.target.closest("button, a, input, select, label")) {
      if (owner === el) hide();
      else show(el);
    } else if (owner && e.target.closest?.("button[title], input[title], select[title]") !== owner) {
      hide();
    }
  });
  document.addEventListener("keydown", (e) => { if (e.key === "Escape") hide(); });
  // The page or a panel (the case column) scrolled: the bubble follows its element.
  document.addEventListener("scroll", () => { if (owner) show(owner); }, {capture: true, passive: true});
}
