"""Property-based run of schemathesis against /openapi.json: no 5xx for any generated request,
and every response as the schema declares it (its status code, content type, headers and body
against the route's declared model), so the OpenAPI schema cannot drift from what is sent.

The operations are driven through schemathesis's documented Python API (each operation's
``as_strategy()`` under Hypothesis's own ``@given``) rather than ``@schema.parametrize()``
on a ``schemathesis.pytest.from_fixture`` schema: that lazy pytest integration rewrites the
private ``Node._nodeid`` attribute, which pytest 9.2 no longer has (``AttributeError:
'Function' object has no attribute '_nodeid'`` with schemathesis 4.32.5).  Driving the
operations here depends on no pytest internals.
"""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

schemathesis = pytest.importorskip("schemathesis")
from schemathesis import GenerationMode  # noqa: E402
from schemathesis.checks import (  # noqa: E402
    content_type_conformance,
    not_a_server_error,
    response_headers_conformance,
    response_schema_conformance,
    status_code_conformance,
)

#: What every response must satisfy.
CHECKS = [not_a_server_error, status_code_conformance, content_type_conformance,
          response_headers_conformance, response_schema_conformance]

# Generated cases per operation, drawn (as schemathesis's own pytest integration draws them) from
# either generation mode: positive (schema-valid inputs) or negative (schema-invalid ones).
MAX_EXAMPLES = 12
# No ``explain`` phase (as in schemathesis's own runs): it reruns failing cases only to list
# the lines they covered, noise next to the curl reproduction schemathesis reports.
HYPOTHESIS_SETTINGS = settings(max_examples=MAX_EXAMPLES, deadline=None, derandomize=True,
                               database=None, suppress_health_check=list(HealthCheck),
                               phases=[phase for phase in Phase if phase is not Phase.explain])


@pytest.fixture(scope="module")
def api_schema(http_settings):
    from brdfdiff.http import create_app

    # A tight pool, as a small deployment would run it.  (Requests here are sequential, so
    # saturation is not expected; a 503 would fail not_a_server_error like any other 5xx.)
    app = create_app(http_settings.with_(workers=2, max_queue=4))
    return schemathesis.openapi.from_asgi("/openapi.json", app)


def _operations(schema):
    """Every operation of ``schema`` (a path -> method -> APIOperation mapping)."""
    return [operation for path in schema for operation in schema[path].values()]


def _check(case) -> None:
    response = case.call(timeout=30)
    case.validate_response(response, checks=CHECKS)
    assert response.status_code < 500 or response.status_code == 503, response.text


def _run(strategy, max_examples: int) -> None:
    """Run ``_check`` on cases drawn from ``strategy`` as one Hypothesis test."""

    @settings(HYPOTHESIS_SETTINGS, max_examples=max_examples)
    @given(case=strategy)
    def run(case):
        _check(case)

    run()


def test_no_server_errors_and_every_response_as_declared(api_schema):
    operations = _operations(api_schema)
    # Every operation of the schema is driven, none silently dropped.
    assert operations and len(operations) == len(api_schema), [op.label for op in operations]

    failures: list[tuple[str, BaseException]] = []
    for operation in operations:
        # Not one run per mode: an operation without parameters (GET /v1/health) has no
        # negative inputs at all, which Hypothesis would report as Unsatisfiable.
        fuzzing = st.one_of([operation.as_strategy(generation_mode=mode)
                             for mode in GenerationMode])
        runs = [("generated", fuzzing, MAX_EXAMPLES)]
        # The schema's own examples (the compare and render bodies): the requests that reach
        # the CPU path, which random inputs rarely pass validation for.
        examples = operation.get_strategies_from_examples()
        if examples:
            runs.append(("examples", st.one_of(examples), 2 * len(examples)))
        for kind, strategy, max_examples in runs:
            try:
                _run(strategy, max_examples)
            # Check failures come as schemathesis's FailureGroup, a BaseExceptionGroup.
            except (Exception, BaseExceptionGroup) as exc:  # reported together below
                failures.append((f"{operation.label} ({kind})", exc))

    if failures:
        import traceback

        report = "\n\n".join(f"{label}:\n{''.join(traceback.format_exception_only(exc))}"
                             for label, exc in failures)
        pytest.fail(f"{len(failures)} failing operation run(s):\n\n{report}", pytrace=False)


def test_the_conformance_checks_catch_a_drifted_response(http_settings):
    """The same checks on an app whose health body no longer matches its declared model (a
    wrapper rewrites it): the drift is caught, so a passing run above means conformance."""
    import json

    from brdfdiff.http import create_app

    app = create_app(http_settings)

    async def drifted(scope, receive, send):
        if scope["type"] != "http" or scope["path"] != "/v1/health":
            return await app(scope, receive, send)
        body = json.dumps({"status": 5, "version": None}).encode()

        async def rewrite(message):
            if message["type"] == "http.response.start":
                headers = [(k, v) for k, v in message["headers"] if k != b"content-length"]
                message = {**message, "headers": headers + [
                    (b"content-length", str(len(body)).encode())]}
            elif message["type"] == "http.response.body":
                message = {**message, "body": body if not message.get("more_body") else b""}
            await send(message)

        await app(scope, receive, rewrite)

    schema = schemathesis.openapi.from_asgi("/openapi.json", drifted)
    [health] = [op for path in schema for op in schema[path].values()
                if op.label == "GET /v1/health"]
    case = health.Case()
    with pytest.raises(BaseException) as info:  # schemathesis's FailureGroup
        case.validate_response(case.call(timeout=30), checks=CHECKS)
    assert "schema" in str(info.value).lower() or "status" in str(info.value)
