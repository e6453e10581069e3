"""Shared schema pieces: strict request base, complex numbers, error bodies, the list envelope."""

from __future__ import annotations

from typing import Annotated, Any, Generic, TypeVar

from pydantic import BaseModel, ConfigDict, Field, model_validator

from ttw_core.params.base import refuse_renamed


class RequestModel(BaseModel):
    """Base of every request body: unknown keys rejected, NaN/inf rejected, and a name that was
    renamed (``peak_nm``, now ``peak_Nm``: ``ttw_core.params.base.RENAMED``) refused at that name
    with what it is called now."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    @model_validator(mode="before")
    @classmethod
    def _refuse_renamed(cls, data: Any) -> Any:
        refuse_renamed(cls, data)
        return data


class ResponseModel(BaseModel):
    model_config = ConfigDict(from_attributes=True)


class Complex(BaseModel):
    """A complex number [1/s for eigenvalues]."""

    re: float
    im: float

    model_config = ConfigDict(json_schema_extra={"examples": [{"re": -2.61, "im": 8.34}]})


class PlausibilityWarningOut(BaseModel):
    """A possible but unusual parameter set (``params.plausibility()``): which fields, and why."""

    fields: list[str] = Field(description="Parameter names involved (dotted for nested sets)")
    message: str

    model_config = ConfigDict(json_schema_extra={"examples": [{
        "fields": ["Jx_kgm2", "mass_kg"], "message": "radius of gyration in roll 0.9 m is unusually large"}]})


class ErrorItem(BaseModel):
    loc: list[str | int] = Field(description="Path of the offending field, e.g. [\"body\", \"parameters\", \"castor_trail_m\"]")
    msg: str
    type: str


class ValidationErrorResponse(BaseModel):
    """422: what is wrong and where (FastAPI's format, without the echoed input)."""

    detail: list[ErrorItem]

    model_config = ConfigDict(json_schema_extra={"examples": [{"detail": [
        {"loc": ["body", "parameters", "castor_trail_m"], "msg": "Input should be less than 0.5",
         "type": "less_than"}]}]})


class ErrorResponse(BaseModel):
    """4xx/5xx other than 422."""

    detail: str

    model_config = ConfigDict(json_schema_extra={"examples": [{"detail": "vehicle 12 not found"}]})


#: Most keys of a ``parameters`` object in a request (a parameter set has far fewer; a body with
#: 100 k keys is refused by the schema at once instead of producing 100 k errors).
MAX_PARAMETER_KEYS = 1000

#: A database id (bounded so that every backend can hold it: the id columns are 32-bit integers on
#: PostgreSQL, so a larger id is a 422, never a 500).
MAX_ID = 2**31 - 1
DbId = Annotated[int, Field(ge=1, le=MAX_ID)]

#: A name's allowed characters: no control characters (PostgreSQL text cannot hold NUL; a name with a
#: newline or an escape would garble every listing).
NAME_PATTERN = r"^[^\x00-\x1f\x7f]*$"

T = TypeVar("T")


class Page(BaseModel, Generic[T]):
    """The envelope of every collection: one page of ``items`` (oldest first unless the route says
    otherwise), the number of records on all pages, and the page asked for."""

    items: list[T]
    total: int = Field(ge=0, description="Number of records (all pages)")
    limit: int = Field(ge=1, description="Most items per page (the `limit` query parameter)")
    offset: int = Field(ge=0, description="Items skipped (the `offset` query parameter)")

    model_config = ConfigDict(json_schema_extra={"examples": [{"items": [], "total": 0, "limit": 100, "offset": 0}]})


#: The paging query parameters of every collection route.
LIMIT_DOC = "Most items per page"
OFFSET_DOC = "Items to skip"


def responses(*codes: int, extra: dict[int, dict[str, Any]] | None = None) -> dict[int | str, dict[str, Any]]:
    """OpenAPI ``responses`` for the error statuses a route can answer."""
    text = {
        400: "Malformed request (e.g. a body that is not UTF-8)",
        401: "Missing or wrong bearer token (only when TTW_API_TOKEN is set)",
        404: "Unknown id or name",
        409: "Conflict (duplicate name, or the delete would orphan data)",
        413: "Request body or upload above the limit",
    }
    out: dict[int | str, dict[str, Any]] = {}
    for code in sorted({400, *codes}):
        out[code] = {"model": ErrorResponse, "description": text.get(code, "Error")}
    out[422] = {"model": ValidationErrorResponse, "description": "Invalid request: `loc` names the field"}
    out.update(extra or {})
    return out
