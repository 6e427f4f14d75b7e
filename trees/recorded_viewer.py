"""``foldtree viewer RUN_DIR``: the tree viewer on a finished (or interrupted) run's tree log.

The page is the live viewer's, in recorded mode: the whole log is loaded at once and the
timeline scrubs, steps and plays through it; the camera image of the garment being folded is
that garment's ``before.png`` from the run folder.
"""

from __future__ import annotations

from pathlib import Path

from skeleton.errors import InputError
from trees.tree_log import read_tree_log
from vr_bridge.web.app import WebApp
from vr_bridge.web.http_server import Request, Response


def serve_recording(
    run_dir: str | Path,
    *,
    host: str = "127.0.0.1",
    port: int = 8765,
    require_token: bool | None = None,
) -> WebApp:
    """Start a web app serving the recording in ``run_dir``; the caller closes it."""
    folder = Path(run_dir)
    if not folder.is_dir():
        raise InputError(f"{folder} is not a folder (give the --out folder of a 'foldtree run')")
    structure, records = read_tree_log(folder)
    app = WebApp(host=host, port=port, require_token=require_token, live=False)
    app.load_recording(structure, records)
    add_garment_images(app, folder)
    app.start()
    return app


def add_garment_images(app: WebApp, folder: Path) -> None:
    """``GET /api/garment?index=N&image=before|after``: a garment's image from the run folder."""

    def garment_image(request: Request) -> Response:
        index = request.query.get("index", "")
        image = request.query.get("image", "before")
        if not index.isdigit() or image not in ("before", "after"):
            raise InputError("give ?index=N&image=before|after")
        matches = sorted((folder / "garments").glob(f"{int(index):03d}_*/{image}.png"))
        if not matches:
            return Response.error(404, f"garment {index} has no {image}.png in {folder}")
        return Response(200, matches[0].read_bytes(), "image/png")

    app.server.route("GET", "/api/garment", garment_image)
