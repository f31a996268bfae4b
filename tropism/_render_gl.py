"""The off-screen window a render's :class:`~tropism._render_scene.Scene` draws into: VTK's
render window, renderer, actors, colour bar and text, set up as pyvista's ``Plotter`` sets
them up for the calls the scene makes (its default theme: the light kit, the surface
properties, fonts and colour-bar layout), so the pictures are the same to the byte.

Why not pyvista's ``Plotter``: importing ``pyvista.plotting`` imports every plotting
module and, through them, ``matplotlib.pyplot`` (~75 MB of a render's ~335 MB peak, and
~0.7 s); the meshes themselves stay pyvista's (``pyvista`` alone does not import its
plotting layer). The colour maps are :mod:`tropism._colormaps`.
"""

from __future__ import annotations

import numpy as np
from vtkmodules import vtkRenderingFreeType as _freetype  # noqa: F401  (text rendering)
from vtkmodules import vtkRenderingOpenGL2 as _opengl  # noqa: F401  (the OpenGL backend)
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
from vtkmodules.vtkCommonCore import vtkLookupTable, vtkPoints, vtkStringArray
from vtkmodules.vtkCommonDataModel import vtkPolyData
from vtkmodules.vtkCommonMath import vtkMatrix4x4
from vtkmodules.vtkRenderingAnnotation import vtkScalarBarActor
from vtkmodules.vtkRenderingCore import (
    vtkActor,
    vtkActor2D,
    vtkDataSetMapper,
    vtkLightKit,
    vtkRenderer,
    vtkRenderWindow,
    vtkTextActor,
    vtkWindowToImageFilter,
)
from vtkmodules.vtkRenderingLabel import vtkLabelPlacementMapper, vtkPointSetToLabelHierarchy

from ._colormaps import table

__all__ = ["Window"]

_NAMED = {"white": "#ffffff", "black": "#000000", "gold": "#ffd700", "goldenrod": "#daa520",
          "gray": "#808080"}  # the names the scene uses, as pyvista (CSS) spells them


def _rgb(color) -> tuple[float, float, float]:
    """``(r, g, b)`` in 0..1 of a colour name above or ``#rrggbb`` (as pyvista's
    ``Color.float_rgb``: the byte over 255)."""
    c = _NAMED.get(color, color)
    if not (c.startswith("#") and len(c) == 7):
        raise ValueError(f"colour {color!r}: a name of {sorted(_NAMED)} or #rrggbb")
    return tuple(int(c[k:k + 2], 16) / 255.0 for k in (1, 3, 5))


def _text_property(prop, size: int, color, bold: bool = False) -> None:
    prop.SetFontFamilyToArial()
    prop.SetFontSize(size)
    prop.SetColor(_rgb(color))
    prop.SetBold(bold)
    prop.SetItalic(False)
    prop.SetShadow(False)


class Window:
    """One off-screen renderer of ``size`` ``(width, height)`` with a white background and
    the light kit (pyvista's default lighting), no multisampling unless asked."""

    def __init__(self, size, multisamples: int = 0):
        rw = self.render_window = vtkRenderWindow()
        rw.SetMultiSamples(multisamples)
        rw.SetBorders(True)
        ren = self.renderer = vtkRenderer()
        ren.AutomaticLightCreationOff()
        rw.AddRenderer(ren)
        # pyvista's second layer (its shadow renderer): empty, drawn over the first
        rw.SetNumberOfLayers(2)
        over = self._over = vtkRenderer()
        rw.AddRenderer(over)
        over.SetLayer(1)
        over.SetInteractive(False)
        rw.SetOffScreenRendering(1)
        rw.SetSize(int(size[0]), int(size[1]))
        for r in (ren, over):
            r.SetBackground(1.0, 1.0, 1.0)
            r.SetGradientBackground(False)
            kit = vtkLightKit()
            r.RemoveAllLights()
            kit.AddLightsToRenderer(r)
            lights = r.GetLights()
            lights.InitTraversal()
            for _ in range(lights.GetNumberOfItems()):
                # pyvista copies the kit's lights with their colours in whole bytes
                light = lights.GetNextItem()
                for get, put in ((light.GetAmbientColor, light.SetAmbientColor),
                                 (light.GetDiffuseColor, light.SetDiffuseColor),
                                 (light.GetSpecularColor, light.SetSpecularColor)):
                    put(tuple(round(255 * c) / 255.0 for c in get()))
            r.LightFollowCameraOn()
        self.size = (int(size[0]), int(size[1]))

    # -- what the scene draws -------------------------------------------------------------

    def add_mesh(self, mesh, color=None, scalars: str | None = None, cmap: str = "viridis",
                 clim=None, smooth_shading: bool = False, lighting: bool = True,
                 line_width: float | None = None, opacity: float = 1.0,
                 scalar_bar: dict | None = None) -> vtkActor:
        """A pyvista mesh as ``add_mesh`` draws it: one colour, or its point array
        ``scalars`` through ``cmap`` over ``clim`` (with a colour bar of
        ``scalar_bar``'s arguments when given)."""
        mapper = vtkDataSetMapper()
        lut = self._lut("viridis")
        mapper.SetLookupTable(lut)
        mapper.SetInterpolateScalarsBeforeMapping(True)
        mapper.SetInputData(mesh)
        if scalars is not None:
            mapper.SetScalarModeToUsePointData()
            mesh.GetPointData().SetActiveScalars(scalars)
            mapper.SetScalarRange(float(clim[0]), float(clim[1]))
            lut.SetRange(float(clim[0]), float(clim[1]))
            lut.SetTable(numpy_to_vtk(table(cmap)))
            lut.SetNanColor(169 / 255.0, 169 / 255.0, 169 / 255.0, 1.0)
            mapper.SetColorModeToMapScalars()
            mapper.SetScalarVisibility(True)
        else:
            mapper.SetScalarVisibility(False)
        actor = vtkActor()
        actor.SetMapper(mapper)
        actor.SetUserMatrix(vtkMatrix4x4())
        prop = actor.GetProperty()
        rgb = _rgb("#add8e6" if color is None else color)  # pyvista's default: light blue
        prop.SetInterpolationToPhong() if smooth_shading else prop.SetInterpolationToFlat()
        prop.SetPointSize(5.0)
        prop.SetAmbient(0.0)
        prop.SetDiffuse(1.0)
        prop.SetSpecular(0.0)
        prop.SetSpecularPower(100.0)
        prop.SetColor(rgb)
        prop.SetRepresentationToSurface()
        prop.SetEdgeColor(0.0, 0.0, 0.0)
        prop.SetEdgeVisibility(False)
        prop.SetLineWidth(1.0 if line_width is None else float(line_width))
        prop.SetLighting(lighting)
        prop.SetOpacity(float(opacity))
        prop.BackfaceCullingOff()
        prop.FrontfaceCullingOff()
        self.renderer.AddActor(actor)
        if scalars is not None and scalar_bar is not None:
            self._scalar_bar(lut, **scalar_bar)
        return actor

    def _lut(self, cmap: str) -> vtkLookupTable:
        lut = vtkLookupTable()
        lut.SetTable(numpy_to_vtk(table(cmap)))
        return lut

    def _scalar_bar(self, lut, title: str, color, vertical: bool, position_x: float,
                    position_y: float, height: float, width: float, fmt: str, n_labels: int,
                    title_font_size: int, label_font_size: int) -> None:
        bar = vtkScalarBarActor()
        bar.SetLookupTable(lut)
        bar.SetMaximumNumberOfColors(256)
        bar.SetDrawTickLabels(True)
        bar.SetNumberOfLabels(n_labels)
        bar.SetHeight(height)
        bar.SetWidth(width)
        bar.SetPosition(position_x, position_y)
        bar.SetLabelFormat(fmt)
        bar.SetOrientationToVertical() if vertical else bar.SetOrientationToHorizontal()
        bar.SetUnconstrainedFontSize(True)
        bar.SetAnnotationTextScaling(False)
        for p in (bar.GetLabelTextProperty(), bar.GetAnnotationTextProperty()):
            _text_property(p, label_font_size, color)
        bar.SetTitle(title)
        tp = bar.GetTitleTextProperty()
        tp.SetJustificationToCentered()
        _text_property(tp, title_font_size, color)
        bar.SetDrawFrame(False)
        self.renderer.AddViewProp(bar)

    def add_text(self, text: str, position, font_size: int, color) -> vtkTextActor:
        """Text at pixel ``position`` from the lower left (pyvista's ``add_text``: its
        font size is twice the one asked for)."""
        actor = vtkTextActor()
        actor.SetInput(text)
        actor.SetPosition(float(position[0]), float(position[1]))
        _text_property(actor.GetTextProperty(), int(font_size * 2), color)
        actor.SetPickable(False)
        self.renderer.AddViewProp(actor)
        return actor

    def add_point_label(self, point, text: str, font_size: int, color) -> None:
        """A bold label at world ``point``, always drawn (no box, no point)."""
        pts = vtkPolyData()
        p = vtkPoints()
        p.SetData(numpy_to_vtk(np.asarray([point], float), deep=True))
        pts.SetPoints(p)
        labels = vtkStringArray()
        labels.SetName("labels")
        labels.InsertNextValue(text)
        pts.GetPointData().AddArray(labels)
        hier = vtkPointSetToLabelHierarchy()
        hier.SetLabelArrayName("labels")
        hier.SetInputData(pts)
        mapper = vtkLabelPlacementMapper()
        mapper.SetInputConnection(hier.GetOutputPort())
        mapper.SetShapeToNone()
        mapper.SetStyleToFilled()
        mapper.SetBackgroundColor(0.5019607843137255, 0.5019607843137255, 0.5019607843137255)
        mapper.SetBackgroundOpacity(1.0)
        mapper.SetMargin(3)
        _text_property(hier.GetTextProperty(), font_size, color, bold=True)
        actor = vtkActor2D()
        actor.SetMapper(mapper)
        actor.SetPickable(False)
        self.renderer.AddViewProp(actor)

    def set_camera(self, position, focal, up, parallel_scale: float, clipping_range) -> None:
        """A parallel projection from ``position`` at ``focal``, in pyvista's order of
        setting them (the camera's derived values depend on it)."""
        ren = self.renderer
        cam = ren.GetActiveCamera()
        cam.SetPosition(position)
        ren.ResetCameraClippingRange()
        cam.SetFocalPoint(focal)
        cam.SetViewUp(up)
        ren.ResetCameraClippingRange()
        cam.SetParallelScale(cam.GetDistance() * np.sin(0.5 * np.radians(cam.GetViewAngle())))
        cam.SetParallelProjection(True)
        cam.SetParallelScale(parallel_scale)
        cam.SetClippingRange(*clipping_range)

    # -- pictures -------------------------------------------------------------------------

    def image(self) -> np.ndarray:
        """Render, and the picture ``(height, width, 3)`` uint8 (top row first)."""
        self.render_window.Render()
        grab = vtkWindowToImageFilter()
        grab.SetInput(self.render_window)
        grab.SetScale(1)
        grab.FixBoundaryOn()
        grab.ShouldRerenderOff()
        grab.SetInputBufferTypeToRGB()
        grab.ReadFrontBufferOn()
        grab.Update()
        out = grab.GetOutput()
        w, h, _ = out.GetDimensions()
        a = vtk_to_numpy(out.GetPointData().GetScalars()).reshape(h, w, -1)
        return a[::-1].copy()

    def close(self) -> None:
        rw = self.render_window
        if rw is not None:
            rw.Finalize()
            self.render_window = None
