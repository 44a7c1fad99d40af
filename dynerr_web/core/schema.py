"""The OpenAPI schema's error responses: what every endpoint can answer besides its success.

drf-spectacular documents only the success of an operation; a client (or schemathesis) then
meets undocumented 400/401/403/404s. :class:`DynerrAutoSchema` adds them where they can
happen, with the body DRF gives them (``{"detail": "...", "code": "..."}``, or per field
``{"field": ["message", ...], "errors": {"field": [{"message": "...", "code": "..."}]}}``; the
codes are stable, see core/api.py ``exception_handler``):

- 401 (no or bad token, with ``WWW-Authenticate: Token``) and 403 (a role that may not) on
  every operation;
- 400 on every write and on every operation with query parameters (validated filters);
- 404 on every operation with a path parameter, and on paginated lists (a page past the end);
- 413 on multipart uploads (the request size limit).
"""

from __future__ import annotations

from drf_spectacular.openapi import AutoSchema

__all__ = ["CODED_MESSAGE_SCHEMA", "DETAIL_ERROR_SCHEMA", "ERROR_SCHEMA", "DynerrAutoSchema"]

#: One message of a field with its stable code.
CODED_MESSAGE_SCHEMA = {
    "type": "object",
    "properties": {
        "message": {"type": "string"},
        "code": {
            "type": "string",
            "description": "stable code of the refusal, e.g. required, band_order",
        },
    },
    "required": ["message", "code"],
}

ERROR_SCHEMA = {
    "type": "object",
    "description": 'DRF\'s error body: {"detail": text, "code": code} or {field: '
    '[messages], "errors": {field: [{"message": text, "code": code}]}}',
    "properties": {
        # not "code": a 400 names its fields, and a field may be called "code"
        "errors": {
            "type": "object",
            "description": "each field's messages with their codes",
            "additionalProperties": {"type": "array", "items": CODED_MESSAGE_SCHEMA},
        },
    },
    "additionalProperties": True,
}

#: The body of an error that is not a 400: {"detail": text, "code": code}.
DETAIL_ERROR_SCHEMA = {
    **ERROR_SCHEMA,
    "properties": {
        "code": {
            "type": "string",
            "description": 'stable code of a {"detail": text} error, '
            "e.g. not_found, permission_denied",
        },
    },
}

_TEXT = {
    "400": "the input or a query parameter is not valid (each field's messages and codes)",
    "401": "not authenticated: send 'Authorization: Token <key>' (see WWW-Authenticate)",
    "403": "authenticated, but the role may not do this",
    "404": "no such object (or a page past the end of the list)",
    "413": "the request is larger than the upload limit",
}


class DynerrAutoSchema(AutoSchema):
    """drf-spectacular's schema plus the error responses each operation can give."""

    def _error_codes(self) -> list[str]:
        codes = ["401", "403"]
        method = self.method.upper()
        if (
            method in {"POST", "PUT", "PATCH"}
            or self._is_list_view()
            or any(p.get("in") == "query" for p in self._get_parameters())
        ):
            codes.append("400")
        if "{" in self.path or self._is_list_view():
            codes.append("404")
        if method in {"POST", "PUT", "PATCH"}:
            codes.append("413")
        return codes

    def _get_response_bodies(self, direction="response"):
        responses = super()._get_response_bodies(direction)
        if direction != "response":
            return responses
        for code in self._error_codes():
            if code not in responses:
                schema = ERROR_SCHEMA if code == "400" else DETAIL_ERROR_SCHEMA
                entry = {
                    "description": _TEXT[code],
                    "content": {"application/json": {"schema": dict(schema)}},
                }
                if code == "401":
                    entry["headers"] = {
                        "WWW-Authenticate": {"schema": {"type": "string"}, "description": "Token"}
                    }
                responses[code] = entry
        return responses
