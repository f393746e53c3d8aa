"""``/mode`` and ``/params``: live switching and tuning, validated against the config models."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Body, HTTPException, status

from app.api.deps import Command, Nav, Read, Settings
from app.api.models import (
    ModeRequest,
    ModeResponse,
    ParamsResponse,
    PresetRequest,
    PresetSaveRequest,
    TunableModel,
)
from app.service.presets import all_presets, resolve_preset, save_preset
from stack.config import ParamError, StackConfig, tunables

router = APIRouter(tags=["params"])

_PATCH_EXAMPLE = {"ground.csf.rigidness": 2, "mapping.costmap.inflation_radius": 0.8}


def _leaf_schemas() -> dict[str, dict[str, Any]]:
    """Each tunable's JSON Schema exactly as pydantic validates it (types, unions with null,
    ``minimum`` / ``exclusiveMinimum``...), keyed by its dotted path."""
    root = StackConfig.model_json_schema()
    defs = root.get("$defs", {})

    def resolve(schema: dict[str, Any]) -> dict[str, Any]:
        while "$ref" in schema:
            schema = defs[schema["$ref"].rsplit("/", 1)[-1]]
        return schema

    out: dict[str, dict[str, Any]] = {}

    def walk(schema: dict[str, Any], base: str) -> None:
        for name, prop in resolve(schema).get("properties", {}).items():
            key = base + name
            target = resolve(prop)
            if target.get("type") == "object" and "properties" in target:
                walk(target, key + ".")
            elif key != "name":
                out[key] = {k: v for k, v in prop.items() if k not in ("title", "default")}

    walk(root, "")
    return out


def params_json_schema() -> dict[str, Any]:
    """The PATCH /params body as JSON Schema, one optional property per tunable (derived from the config
    models, so /docs lists every dotted key with its exact bounds)."""
    props = {t.key: {"description": t.description or t.key} for t in tunables(StackConfig())}
    for key, schema in _leaf_schemas().items():
        props[key] = {**schema, "description": props.get(key, {}).get("description") or key}
    schema = {
        "type": "object",
        "additionalProperties": False,
        "minProperties": 1,
        "properties": props,
        "example": _PATCH_EXAMPLE,
    }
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
    if not params:
        raise ParamError([("body", "no parameter given")])
    nav.patch_params(params, strict=True)  # ParamError -> 422 naming the key (handler in app.api.app)
    return _params(nav)


@router.get("/params/presets", dependencies=[Read])
def get_presets(settings: Settings) -> list[str]:
    """Built-in presets, then the user's (``POST /params/preset/save``)."""
    return all_presets(settings.presets_dir)


@router.post("/params/preset", dependencies=[Command], responses={404: {"description": "unknown preset"}})
def post_preset(body: PresetRequest, nav: Nav, settings: Settings) -> ParamsResponse:
    """Load a preset, built-in or the user's (with the current world's overrides), keeping the mode."""
    try:
        preset = resolve_preset(body.name, settings.presets_dir)
    except FileNotFoundError as err:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"name: {err}") from None
    nav.use_preset(preset)
    return _params(nav)


@router.post(
    "/params/preset/save",
    dependencies=[Command],
    status_code=status.HTTP_201_CREATED,
    responses={409: {"description": "no user preset folder configured"}},
)
def save_user_preset(body: PresetSaveRequest, nav: Nav, settings: Settings) -> ParamsResponse:
    """Save the live params as user preset ``name`` (overwrites the user's own; a built-in name is 422);
    ``POST /params/preset`` and ``serve --preset`` load it."""
    if settings.presets_dir is None:
        raise HTTPException(status.HTTP_409_CONFLICT, "name: this service has no user preset folder")
    try:
        save_preset(body.name, nav.config, settings.presets_dir)
    except ValueError as err:
        raise ParamError([("name", str(err))]) from None
    nav.use_config(nav.config.model_copy(update={"name": body.name}))
    return _params(nav)
