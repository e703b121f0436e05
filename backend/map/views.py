"""The map's settings and offline tiles."""

from typing import Annotated

from fastapi import APIRouter, Path
from fastapi.responses import Response

from backend.api.deps import CurrentUser
from backend.map import service
from backend.map.schemas import MapConfig

router = APIRouter(prefix="/map", tags=["map"])


@router.get("/config", response_model=MapConfig)
def get_map_config(_: CurrentUser) -> MapConfig:
    """The map's optional offline tile source (UAVSIM_MAP_TILES_URL or UAVSIM_MAP_MBTILES)."""
    return service.map_config()


@router.get(
    "/tiles/{z}/{x}/{y}",
    response_class=Response,
    responses={
        200: {"content": {"image/png": {}, "image/jpeg": {}, "image/webp": {}}, "description": "the tile"},
        404: {"description": "no MBTiles configured, or no such tile in it"},
    },
)
def get_tile(
    _: CurrentUser,
    z: Annotated[int, Path(ge=0, le=24)],
    x: Annotated[int, Path(ge=0, le=2**24 - 1)],
    y: Annotated[int, Path(ge=0, le=2**24 - 1)],
) -> Response:
    """One raster tile (XYZ numbering) out of the MBTiles file UAVSIM_MAP_MBTILES."""
    data, media = service.mbtiles_tile(z=z, x=x, y=y)
    return Response(data, media_type=media, headers={"Cache-Control": "private, max-age=86400"})
