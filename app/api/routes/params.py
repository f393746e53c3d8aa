"""``/mode`` and ``/params``: live switching and tuning, validated against the config models."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Body, HTTPException, status

from app.api.deps import Command, Nav, Read
from app.api.models import ModeRequest, ModeResponse, ParamsResponse, PresetRequest, TunableModel
from stack.config import StackConfig, list_presets, tunables

router = APIRouter(tags=["params"])

_PATCH_EXAMPLE = {"ground.csf.rigidness": 2, "mapping.costmap.inflation_radius": 0.8}
_JSON_TYPES = {"float": "number", "int": "integer", "bool": "boolean", "str": "string", "list": "array"}


def params_json_schema() -> dict[str, Any]:
    """The PATCH /params body as JSON Schema, one optional property per tunable (derived from the config
    models, so /docs lists every dotted key with its bounds)."""
    props: dict[str, Any] = {}
    for t in tunables(StackConfig()):
        prop: dict[str, Any] = {"description": t.description or t.key}
        if t.type == "choice":
            prop["enum"] = list(t.choices or ())
        else:
            prop["type"] = _JSON_TYPES.get(t.type, "string")
        if t.ge is not None:
            prop["minimum"] = t.ge
        if t.le is not None:
            prop["maximum"] = t.le
        props[t.key] = prop
    schema = {"type": "object", "additionalProperties": False, "properties": props, "example": _PATCH_EXAMPLE}
    return {"requestBody": {"required": True, "content": {"application/json": {"schema": schema}}}}


def _mode(nav) -> ModeResponse:
    return ModeResponse(perception=nav.mode, depth_model=nav.depth_model)


@router.get("/mode", dependencies=[Read])
def get_mode(nav: Nav) -> ModeResponse:
    return _mode(nav)


@router.put("/mode", dependencies=[Command])
def put_mode(body: ModeRequest, nav: Nav) -> ModeResponse:
    """Switch LiDAR / mono; the perception stage applies it before its next cycle."""
    nav.set_mode(body.perception)
    return _mode(nav)


def _params(nav) -> ParamsResponse:
    cfg = nav.config
    return ParamsResponse(
        preset=cfg.name, version=nav.config_version, values={t.key: t.value for t in tunables(cfg)}
    )


@router.get("/params", dependencies=[Read])
def get_params(nav: Nav) -> ParamsResponse:
    """Every tunable as a dotted key (``ground.csf.rigidness``...)."""
    return _params(nav)


@router.get("/params/schema", dependencies=[Read])
def get_params_schema(nav: Nav) -> list[TunableModel]:
    """Type, bounds, choices and description of every tunable (what the sliders are built from)."""
    return [
        TunableModel(**{**t.__dict__, "choices": list(t.choices) if t.choices else None})
        for t in tunables(nav.config)
    ]


@router.patch(
    "/params",
    dependencies=[Command],
    openapi_extra=params_json_schema(),
    responses={422: {"description": "unknown key or out-of-range value (the message names the key)"}},
)
def patch_params(
    nav: Nav, params: Annotated[dict[str, Any], Body(examples=[_PATCH_EXAMPLE])]
) -> ParamsResponse:
    """Apply dotted keys atomically (all or nothing) and live; each stage picks its section up between two
    steps."""
    nav.patch_params(params)  # ParamError -> 422 naming the key (handler in app.api.app)
    return _params(nav)


@router.get("/params/presets", dependencies=[Read])
def get_presets() -> list[str]:
    return list_presets()


@router.post("/params/preset", dependencies=[Command], responses={404: {"description": "unknown preset"}})
def post_preset(body: PresetRequest, nav: Nav) -> ParamsResponse:
    """Load a preset (with the current world's overrides), keeping the perception mode."""
    if body.name not in list_presets():
        raise HTTPException(
            status.HTTP_404_NOT_FOUND, f"name: no preset {body.name!r} (known: {list_presets()})"
        )
    nav.use_preset(body.name)
    return _params(nav)
