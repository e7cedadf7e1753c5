"""Property-based fuzzing of the OpenAPI: whatever the input, no 5xx, and every answer is one
the document describes (its status, its content type, its body's schema, its headers)."""

import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import (
    content_type_conformance,
    response_headers_conformance,
    response_schema_conformance,
    status_code_conformance,
)

from app.main import create_app
from app.settings import Settings
from tests.support.servers import WITH_VIEWER

# small limits keep every generated run cheap; the fuzzer still explores every field. The ASGI
# transport names its host "testserver": allow it as a lab would its server's name.
app = create_app(Settings(max_duration=5.0, max_samples=5001, max_sweep_runs=50, max_map_samples=400_000,
                          allowed_hosts=["testserver", "localhost"]), with_viewer=WITH_VIEWER)
schema = schemathesis.openapi.from_asgi("/openapi.json", app)
CHECKS = [not_a_server_error, status_code_conformance, content_type_conformance,
          response_schema_conformance, response_headers_conformance]


@schema.parametrize()
@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))
def test_every_answer_is_documented(case):
    case.call_and_validate(checks=CHECKS)
