"""The live run page, its state as Server-Sent Events (twice a second) and as JSON (the
fallback the page polls), and the operator's stop."""

from __future__ import annotations

import json
import threading
import time

from django.conf import settings
from django.contrib import messages
from django.core.exceptions import PermissionDenied, ValidationError
from django.core.serializers.json import DjangoJSONEncoder
from django.http import HttpResponse, HttpResponseRedirect, JsonResponse, StreamingHttpResponse
from django.shortcuts import get_object_or_404
from django.urls import reverse
from django.utils.translation import gettext as _

from dynerr_web.core.permissions import role_required
from dynerr_web.core.roles import EVERYONE, QA, has_role
from dynerr_web.core.views import RoleDetailView

from .models import LiveRun, LiveState
from .services import live_run_stop
from .state import forget_monitor, stream_findings, transport_counts, watch

__all__ = [
    "SSE_INTERVAL_S",
    "SSE_MAX_S",
    "LiveRunDetailView",
    "live_run_events",
    "live_run_state_json",
    "live_run_stop_view",
    "state_payload",
]

#: How often the event stream sends the state, s (the page's poll was as often).
SSE_INTERVAL_S = 0.5
#: How long one event stream lasts, s: then it ends and the browser's EventSource
#: reconnects (a web thread is not held by one page for ever).
SSE_MAX_S = 30.0


_streams_lock = threading.Lock()
_streams_open = 0


def _take_stream() -> bool:
    """One of the process's ``DYNERR_LIVE_SSE_STREAMS`` event streams, if one is free."""
    global _streams_open
    with _streams_lock:
        if _streams_open >= settings.DYNERR_LIVE_SSE_STREAMS:
            return False
        _streams_open += 1
        return True


def _give_stream() -> None:
    global _streams_open
    with _streams_lock:
        _streams_open = max(0, _streams_open - 1)


class _EventStream(StreamingHttpResponse):
    """The event stream; its place among the process's streams is given back once, when the
    server closes the response (the client went away, or the stream ended)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._held = True

    def close(self):
        try:
            super().close()
        finally:
            if self._held:
                self._held = False
                _give_stream()


class LiveRunDetailView(RoleDetailView):
    """σ, its interval, ν, the motion check, the sequential state and the PSD as they grow."""

    read_roles = EVERYONE
    template_name = "benchruns/live_detail.html"
    context_object_name = "live"

    def get_queryset(self):
        return LiveRun.objects.select_related(
            "device__device_model__device_type", "bench", "program", "profile", "operator", "run"
        )

    def get_context_data(self, **kwargs):
        ctx = super().get_context_data(**kwargs)
        ctx["can_stop"] = self.object.state == LiveState.RECORDING and _is_writer(self.request)
        ctx["findings"] = stream_findings(self.object)
        return ctx


def _is_writer(request) -> bool:
    return has_role(request.user, QA)


def state_payload(live: LiveRun) -> dict:
    """The JSON of the live page: the run's state, and while it records :func:`live_state`'s.

    A certain sequential verdict is recorded (and ``run.verdict_certain`` sent) once."""
    body: dict = {
        "id": live.pk,
        "state": live.state,
        "state_display": live.get_state_display(),
        "run_url": reverse("benchruns:run_detail", args=[live.run_id]) if live.run_id else None,
        "error": live.error or None,
        "verdict": live.verdict or None,
        "transport": transport_counts(live),
        "findings": stream_findings(live),
    }
    if live.state != LiveState.RECORDING:
        forget_monitor(live.pk)  # the run's record is its raw log now
    else:
        body["live"] = watch(live).to_dict()
    return body


@role_required(read=EVERYONE)
def live_run_state_json(request, pk: int):
    """``GET`` → :func:`state_payload` (the page polls it twice a second where it has no
    event stream)."""
    live = get_object_or_404(_live_qs(), pk=pk)
    return JsonResponse(state_payload(live), headers={"Cache-Control": "no-store"})


def _live_qs():
    return LiveRun.objects.select_related(
        "device__device_model__device_type", "program", "profile", "operator"
    )


@role_required(read=EVERYONE)
def live_run_events(request, pk: int):
    """``GET`` → ``text/event-stream``: an ``event: state`` with :func:`state_payload` every
    :data:`SSE_INTERVAL_S` (the JSON endpoint's body) while the run records, the last one
    once it stopped, then ``event: end``; a stream lasts :data:`SSE_MAX_S` at most (the
    browser reconnects: ``retry`` 1 s).

    Each stream holds a web thread: with ``DYNERR_LIVE_SSE_STREAMS`` streams open in this
    process the answer is 503 (``Retry-After``), and the page polls the state JSON instead.
    """
    live = get_object_or_404(_live_qs(), pk=pk)
    if not _take_stream():
        busy = HttpResponse(
            _("Every live stream of this server is in use; the page polls the state instead."),
            status=503,
            content_type="text/plain; charset=utf-8",
        )
        busy["Retry-After"] = "30"
        return busy

    def stream():
        began = time.monotonic()
        yield "retry: 1000\n\n"
        current = live
        while True:
            body = state_payload(current)
            yield "event: state\ndata: " + json.dumps(body, cls=DjangoJSONEncoder) + "\n\n"
            if body["state"] != LiveState.RECORDING:
                yield "event: end\ndata: " + json.dumps({"state": body["state"]}) + "\n\n"
                break
            if time.monotonic() - began >= SSE_MAX_S:
                break
            time.sleep(SSE_INTERVAL_S)
            current = _live_qs().get(pk=pk)
        # The connection the stream read through is closed by Django's request_finished
        # (close_old_connections) when the server closes the response, as for any request;
        # closing it here would also close a test's transaction.

    resp = _EventStream(stream(), content_type="text/event-stream; charset=utf-8")
    resp["Cache-Control"] = "no-store"
    resp["X-Accel-Buffering"] = "no"  # a proxy passes each event on at once
    return resp


@role_required(read=QA, write=QA)
def live_run_stop_view(request, pk: int):
    """``POST [reason]`` → the run stopped by the operator (audited) and handed to the worker;
    back to the live page."""
    live = get_object_or_404(LiveRun, pk=pk)
    back = reverse("benchruns:live_detail", args=[live.pk])
    if request.method != "POST":
        return HttpResponseRedirect(back)
    try:
        live = live_run_stop(live=live, user=request.user, reason=request.POST.get("reason", ""))
    except (ValidationError, PermissionDenied) as err:
        messages.error(request, " ".join(getattr(err, "messages", [str(err)])))
    else:
        if live.state == LiveState.FINISHED:
            messages.success(request, _("The run is stopped; its analysis is queued."))
        else:
            messages.error(request, live.error or _("The run is stopped."))
    return HttpResponseRedirect(back)
