"""The page on a phone (390 px) and in the dark theme, measured in a real Chromium: the sticky top bar never
covers what focus moves to, table headings are whole, every enabled button's text has at least 4.5:1
contrast (WCAG AA) in each of its states (dark and light themes), hints open on focus and on a tap, renamed stations are named
anew for screen readers, new stations do not pile up on one point and detectors get positions."""
from __future__ import annotations

import re
from contextlib import contextmanager

import pytest

from .conftest import Dashboard

AA = 4.5

#: Every kind of button the page has: the run bar's primary, a small primary, plain, ghost and danger ones.
BUTTONS = ["[data-testid=run-button]", "[data-testid=table2-run]", "[data-testid=study-run]",
           "[data-testid=jobs-refresh]", "[data-testid=json-format]", "[data-testid=add-station]",
           "[data-testid=identify-button]", "[data-testid=pin-run]", "[data-testid=export-svg]",
           "[data-testid=job-delete]", "[data-testid=job-open]"]
STATES = {"rest": [], "hover": ["hover"], "active": ["hover", "active"], "focus": ["focus", "focus-visible"]}

#: Colours of an element and its ancestors: text colour, then each background up to the root.
COLOURS = """el => { const out = {color: getComputedStyle(el).color, backgrounds: []};
    for (let n = el; n; n = n.parentElement) out.backgrounds.push(getComputedStyle(n).backgroundColor);
    out.opacity = getComputedStyle(el).opacity; return out; }"""


def rgba(text: str) -> tuple[float, float, float, float]:
    nums = [float(v) for v in re.findall(r"[\d.]+", text)]
    return (*nums[:3], nums[3] if len(nums) > 3 else 1.0)


def luminance(rgb) -> float:
    def channel(c):
        c /= 255
        return c / 12.92 if c <= 0.03928 else ((c + 0.055) / 1.055) ** 2.4
    r, g, b = (channel(c) for c in rgb[:3])
    return 0.2126 * r + 0.7152 * g + 0.0722 * b


def contrast(colours: dict) -> float:
    """Text against the background it is drawn on (the element's, composed over its ancestors')."""
    layers = [rgba(b) for b in colours["backgrounds"]]
    base = next((layer for layer in reversed(layers) if layer[3] == 1.0), (0.0, 0.0, 0.0, 1.0))
    bg = list(base[:3])
    for r, g, b, a in reversed(layers):
        bg = [a * c + (1 - a) * under for c, under in zip((r, g, b), bg)]
    r, g, b, a = rgba(colours["color"])
    fg = [a * c + (1 - a) * under for c, under in zip((r, g, b), bg)]
    hi, lo = sorted((luminance(fg), luminance(bg)), reverse=True)
    return (hi + 0.05) / (lo + 0.05)


@contextmanager
def phone(browser, server, scheme: str = "dark"):
    context = browser.new_context(viewport={"width": 390, "height": 844}, color_scheme=scheme, has_touch=True)
    try:
        page = context.new_page()
        page.set_default_timeout(15_000)
        board = Dashboard(page, server).open()
        yield board
        board.check_clean()
    finally:
        context.close()


@pytest.fixture
def phone_dark(browser, server):
    with phone(browser, server) as board:
        yield board


def covered(page, testid: str) -> dict:
    """Where the element is, and whether the top bar (or anything else) is drawn over its middle."""
    return covered_at(page, f'[data-testid="{testid}"]')


def covered_at(page, selector: str) -> dict:
    return page.evaluate("""sel => { const el = document.querySelector(sel);
        const r = el.getBoundingClientRect(); const bar = document.querySelector('.topbar').getBoundingClientRect();
        const top = document.elementFromPoint(r.left + Math.min(20, r.width / 2), r.top + r.height / 2);
        const onTop = ['sticky', 'fixed'].includes(getComputedStyle(document.querySelector('.topbar')).position);
        return {top: r.top, bottom: r.bottom, barBottom: bar.bottom, visible: r.top >= 0 && r.bottom <= innerHeight,
                clear: !onTop || r.top >= Math.max(0, bar.bottom) || r.bottom <= bar.top,
                hit: !!top && (el === top || el.contains(top)), focused: document.activeElement === el}; }""", selector)


def test_phone_focus_is_never_under_the_top_bar_and_headings_are_whole(phone_dark):
    board = phone_dark
    page = board.page
    board.load_preset("baseline")
    board.shrink_bridge()
    board.run()
    page.wait_for_function("() => document.activeElement?.dataset.testid === 'results-job'")
    page.wait_for_timeout(800)  # the smooth scroll to the results ends
    where = covered(page, "results-job")
    assert where["focused"] and where["visible"] and where["hit"] and where["clear"], where
    # The panel the page scrolled to: its heading is in sight too (the 92 px bar covered it).
    where = covered_at(page, "#results-section > h2")
    assert where["visible"] and where["hit"] and where["clear"], where
    # An error's link moves focus to its field, deep in the form: in sight, not under the bar.
    board.allowed_console.append(r"status of 422")
    page.evaluate("window.scrollTo(0, document.body.scrollHeight)")
    board.el("vehicle-0-speed").fill("-1")
    board.el("run-button").click()
    link = board.el("form-errors").get_by_test_id("error-link").first
    link.wait_for()
    link.click()
    page.wait_for_timeout(500)
    where = covered(page, "vehicle-0-speed")
    assert where["focused"] and where["visible"] and where["hit"] and where["clear"], where
    board.el("vehicle-0-speed").fill("10")
    # Table headings: none has text cut off in its cell, none reaches past the screen where nothing scrolls
    # (captions for screen readers only, visually hidden on purpose, are not shown to be cut).
    cut = page.evaluate("""() => [...document.querySelectorAll('table thead th, table caption')]
        .filter(th => th.offsetParent !== null && !th.closest('.sr-only'))
        .filter(th => { const s = getComputedStyle(th);
            if (th.scrollWidth > th.clientWidth + 1 && (s.overflow !== 'visible' || s.textOverflow === 'ellipsis')) return true;
            const r = th.getBoundingClientRect();
            let n = th.parentElement; while (n && getComputedStyle(n).overflowX === 'visible') n = n.parentElement;
            return !n && r.right > innerWidth + 1; })
        .map(th => th.textContent.trim().slice(0, 40))""")
    assert cut == [], cut
    # A caption stays on the screen, wrapped, even over a table that scrolls sideways.
    wide = page.evaluate("""() => [...document.querySelectorAll('table caption')].filter(c => c.offsetParent !== null)
        .filter(c => c.getBoundingClientRect().right > innerWidth || c.getBoundingClientRect().left < 0)
        .map(c => c.textContent.trim().slice(0, 40))""")
    assert wide == [], wide
    # The charts' legends sit under the plot here, out of the toolbar's way (exports put them back on top).
    legend = page.evaluate("document.querySelector('[data-testid=force-chart-0]').layout.legend")
    assert legend["yref"] == "container" and legend["yanchor"] == "bottom", legend
    exported = page.evaluate("""async () => { const m = await import('/js/export.js');
        return m.exportFigure(document.querySelector('[data-testid=force-chart-0]')).layout.legend; }""")
    assert exported.get("yref") != "container" and exported["yanchor"] == "bottom" and exported["y"] > 1, exported
    widths = page.evaluate("""() => [document.documentElement.scrollWidth, window.innerWidth,
        [...document.querySelectorAll('body *')].filter(e => e.getBoundingClientRect().right > innerWidth + 1)
          .filter(e => { for (let n = e.parentElement; n; n = n.parentElement) if (getComputedStyle(n).overflowX !== 'visible') return false; return true; })
          .slice(0, 8).map(e => `${e.tagName}.${e.className}[${e.dataset.testid || ''}] ${Math.round(e.getBoundingClientRect().right)}`)]""")
    assert widths[0] <= widths[1], widths


@pytest.mark.parametrize("scheme", ["dark", "light"])
def test_buttons_meet_aa_in_every_state(browser, server, scheme):
    with phone(browser, server, scheme) as board:
        measured = button_contrasts(board)
    low = {k: v for k, v in measured.items() if v < AA}
    assert not low, low
    assert measured[("[data-testid=run-button]", "hover")] >= AA  # dark: 2.17:1 before


def button_contrasts(board) -> dict:
    """Each button's text contrast in each state, its pseudo-classes forced through the DevTools protocol."""
    page = board.page
    board.load_preset("baseline")
    board.shrink_bridge()
    board.run()
    cdp = page.context.new_cdp_session(page)
    cdp.send("DOM.enable")
    cdp.send("CSS.enable")
    root = cdp.send("DOM.getDocument", {"depth": -1})["root"]["nodeId"]
    measured = {}
    for selector in BUTTONS:
        node = cdp.send("DOM.querySelector", {"nodeId": root, "selector": selector})["nodeId"]
        assert node, f"no {selector} on the page"
        el = page.locator(selector).first
        assert el.is_enabled(), selector
        for state, classes in STATES.items():
            cdp.send("CSS.forcePseudoState", {"nodeId": node, "forcedPseudoClasses": classes})
            colours = el.evaluate(COLOURS)
            assert colours["opacity"] == "1", (selector, state, colours)
            measured[(selector, state)] = round(contrast(colours), 2)
        cdp.send("CSS.forcePseudoState", {"nodeId": node, "forcedPseudoClasses": []})
    return measured


def test_hints_open_on_focus_and_tap_and_stations_are_named_anew(phone_dark):
    board = phone_dark
    page = board.page
    el = board.el
    board.load_preset("baseline")
    board.shrink_bridge()
    board.run()
    tip = el("hint-tip")
    formula = el("error-formula")
    formula.focus()
    assert tip.is_visible() and "Σ|F_identified − F_true|" in tip.inner_text()
    assert formula.get_attribute("aria-describedby") == "hint-tip"
    page.keyboard.press("Escape")
    assert tip.is_hidden()
    formula.tap()
    assert tip.is_visible() and "F_true" in tip.inner_text()
    # A table heading with a hint takes focus (it had none) and shows its hint.
    heading = el("stations-table").locator("th[title]").first
    assert heading.get_attribute("tabindex") == "0"
    heading.focus()
    assert tip.inner_text() == heading.get_attribute("title")
    # Renaming a station renames it for screen readers too.
    el("station-3-name").fill("MID")
    for key, text in [("x", "x (m) of station MID"), ("use", "Use for identification: station MID"),
                      ("accel", "Accelerometer: station MID"), ("remove", "Remove station MID")]:
        assert el(f"station-3-{key}").get_attribute("aria-label") == text
    assert page.get_by_label("Use for identification: station MID").is_checked()
    # New stations land on free points of the deck, not all on its centre.
    before = len(board.case_json()["stations"])
    for _ in range(3):
        el("add-station").click()
    stations = board.case_json()["stations"]
    new = [(s["x"], s["y"]) for s in stations[before:]]
    assert len(new) == 3 and len(set(new)) == 3, new
    taken = [(s["x"], s["y"]) for s in stations[:before]]
    assert not set(new) & set(taken), (new, taken)
    # Axle detectors chosen: they get positions ahead of the vehicles' start, which the case then has.
    el("kinematics-source").select_option("detectors")
    positions = board.case_json()["identification"]["kinematics"]["positions"]
    start = board.case_json()["vehicles"][0]["start_position"]
    assert len(positions) == 3 and all(p > start for p in positions) and positions == sorted(positions), positions
    assert el("kinematics-positions").input_value() == ", ".join(f"{p:g}" for p in positions)
