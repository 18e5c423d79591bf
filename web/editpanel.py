"""The Run tab's edit controls: the one-line hint, "Block the way ahead", "Undo my last edit",
"Clear my edits", "Save as scenario" and "Export run".

Split out of `web.panel` so the controls of the visitor's edits (kept by `web.keep`, made by
`web.edits`) are wired in one place. A file is written into the keeper's own folder under a
name it makes (the page sends only the button's click) and is also offered to the page that
asked, as a download.
"""

from __future__ import annotations

import contextlib

from voxelhome.errors import WorldEditError

HINT = "**Click a floor cell in front of the agent to drop a block**; shift-click a block to remove it."


def build_edit_controls(app, gui, g: dict) -> None:
    """Add the controls to the open folder or tab of `gui`, their handles into `g`."""
    g["hint"] = gui.add_markdown(HINT)
    g["block_ahead"] = gui.add_button("Block the way ahead")
    g["undo"] = gui.add_button("Undo my last edit")
    g["clear_edits"] = gui.add_button("Clear my edits")
    g["save_scenario"] = gui.add_button("Save as scenario")
    g["export_run"] = gui.add_button("Export run")

    @g["block_ahead"].on_click
    def _(event) -> None:
        try:
            app.editor.block_the_way()
        except WorldEditError as exc:
            app.note(f"cannot block the way ahead: {exc}")
            tell(event, "Cannot block the way", str(exc), "red")

    g["undo"].on_click(lambda _: app.note(app.keeper.undo()))
    g["clear_edits"].on_click(lambda _: app.note(app.keeper.clear()))

    @g["save_scenario"].on_click
    def _(event) -> None:
        deliver(app, event, app.keeper.save_scenario, "saved the scenario with your edits", "seapot run")

    @g["export_run"].on_click
    def _(event) -> None:
        deliver(app, event, app.keeper.export_run, "exported the run", "")


def deliver(app, event, write, what: str, then: str) -> None:
    """Write a file (`write() -> (path, text)`), say where, and offer it to the asking page."""
    try:
        path, text = write()
    except (OSError, ValueError, TypeError) as exc:
        app.note(f"could not write the file: {type(exc).__name__}: {exc}")
        return
    app.note(f"{what}: {path}" + (f" ({then} {path.name} to run it)" if then else ""))
    with contextlib.suppress(Exception):
        event.client.send_file_download(path.name, text.encode(), save_immediately=True)


def tell(event, title: str, text: str, color: str) -> None:
    with contextlib.suppress(Exception):
        event.client.add_notification(title, text, auto_close_seconds=4.0, color=color)
