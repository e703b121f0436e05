"""What the UI needs to draw its map's base layer."""

from typing import Literal

from pydantic import BaseModel, Field


class MapConfig(BaseModel):
    """The map's optional raster tile source; none means the built-in vector base (graticule, scale) only."""

    tiles_url: str | None = Field(
        None, description="XYZ template (`{z}`, `{x}`, `{y}`) of an offline raster tile source, or none"
    )
    tiles_source: Literal["none", "url", "mbtiles"] = Field(
        "none", description="where the tiles come from: UAVSIM_MAP_TILES_URL, or UAVSIM_MAP_MBTILES served here"
    )
    attribution: str = Field("", description="credit line shown on the map")
    max_zoom: int = Field(19, ge=0, le=24, description="the deepest zoom level the source has")
