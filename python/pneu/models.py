"""Model bindings: flows, valve maps, friction, hysteresis, RLS, projection, controllers and identification."""

__all__: list[str] = []
