"""Property-based fuzzing of the OpenAPI: whatever the input, no 5xx (bounded in examples)."""

import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.checks import not_a_server_error

from app.main import create_app
from app.settings import Settings
from tests.support.servers import WITH_VIEWER

# small limits keep every generated run cheap; the fuzzer still explores every field
app = create_app(Settings(max_duration=5.0, max_samples=5001, max_sweep_runs=50), with_viewer=WITH_VIEWER)
schema = schemathesis.openapi.from_asgi("/openapi.json", app)


@schema.parametrize()
@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))
def test_no_server_errors(case):
    case.call_and_validate(checks=[not_a_server_error])
