"""The study report of a vehicle: ``GET /vehicles/{id}/report``, one self-contained HTML file."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Query
from fastapi.responses import HTMLResponse

from ...schemas.common import MAX_ID, responses
from ...services import reports as service
from ..deps import SessionDep

router = APIRouter(prefix="/vehicles", tags=["validation"])


@router.get("/{vehicle_id}/report",
            responses={200: {"description": "The report", "content": {"text/html": {"schema": {"type": "string"}}}},
                       **responses(404)},
            summary="The study report of a vehicle: one self-contained HTML file (opens offline)",
            description="Versions, the comparison per version, the diagnosis rankings, the accepted changes, the error "
                        "history and their plots, with plotly.js inlined from the server's plotly package, the numbers "
                        "(also as JSON in `<script id=\"report-data\">`) and the software versions. "
                        "`download=true` asks the browser to save it (Content-Disposition: attachment).")
def vehicle_report(vehicle_id: Annotated[int, Path(ge=1, le=MAX_ID)], session: SessionDep,
                   download: Annotated[bool, Query(description="save as a file instead of opening it")] = False,
                   ) -> HTMLResponse:
    html, filename = service.vehicle_report_html(session, vehicle_id)
    disposition = "attachment" if download else "inline"
    return HTMLResponse(html, headers={"Content-Disposition": f'{disposition}; filename="{filename}"',
                                       "Cache-Control": "no-store"})
