"""Live bench runs: a run streamed while the bench moves (issue 21, items 2–4).

``models`` (:class:`LiveRun`, the append-only journal :class:`LiveChunk`), ``services`` (start,
append a chunk — idempotent on its sequence number —, stop and finish into an ordinary bench
run), ``state`` (σ, its interval, ν, the motion check, the PSD so far and the sequential
state: :func:`~.state.live_state`), ``listener`` (the UDP/TCP listener behind
``manage.py bench_listen``: lines ordered by the tag block's ``n:``, losses and repeats
counted; every recording run watched), ``api`` and ``views`` (the append API, the live run
page and its Server-Sent Events).
"""
