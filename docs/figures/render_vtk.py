"""Renders one frame of `powder export --format vtk` offscreen with VTK (the
picture in the README): spheres at their radii coloured by coordination,
mutual-support pairs (bridges) as black tubes, the box's outline.

    python docs/figures/render_vtk.py VTK_DIR CYCLE OUT.png
"""

import sys

import vtk
from vtkmodules.vtkIOXML import vtkXMLPolyDataReader

folder, cycle, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]


def read(name):
    r = vtkXMLPolyDataReader()
    r.SetFileName(f"{folder}/{name}")
    r.Update()
    return r.GetOutput()


spheres = read(f"spheres_{cycle:06d}.vtp")
spheres.GetPointData().SetActiveScalars("radius")
ball = vtk.vtkSphereSource()
ball.SetThetaResolution(20)
ball.SetPhiResolution(14)
glyphs = vtk.vtkGlyph3D()
glyphs.SetInputData(spheres)
glyphs.SetSourceConnection(ball.GetOutputPort())
glyphs.SetScaleModeToScaleByScalar()
glyphs.SetScaleFactor(2.0)  # the source has diameter 1: scale by 2 r
glyphs.SetColorModeToColorByScalar()
colours = vtk.vtkLookupTable()
colours.SetHueRange(0.66, 0.0)
colours.SetTableRange(3, 8)
colours.Build()
mapper = vtk.vtkPolyDataMapper()
mapper.SetInputConnection(glyphs.GetOutputPort())
mapper.SetScalarModeToUsePointFieldData()
mapper.SelectColorArray("coordination")
mapper.SetLookupTable(colours)
mapper.SetScalarRange(3, 8)
balls = vtk.vtkActor()
balls.SetMapper(mapper)
balls.GetProperty().SetOpacity(0.35)

tubes = vtk.vtkTubeFilter()
tubes.SetInputData(read(f"supports_{cycle:06d}.vtp"))
tubes.SetRadius(0.06)
tubes.SetNumberOfSides(10)
tube_mapper = vtk.vtkPolyDataMapper()
tube_mapper.SetInputConnection(tubes.GetOutputPort())
tube_mapper.ScalarVisibilityOff()
pairs = vtk.vtkActor()
pairs.SetMapper(tube_mapper)
pairs.GetProperty().SetColor(0.05, 0.05, 0.05)

box_mapper = vtk.vtkPolyDataMapper()
box_mapper.SetInputData(read("box.vtp"))
box = vtk.vtkActor()
box.SetMapper(box_mapper)
box.GetProperty().SetColor(0.3, 0.3, 0.3)

bar = vtk.vtkScalarBarActor()
bar.SetLookupTable(colours)
bar.SetTitle("contacts")
bar.SetNumberOfLabels(6)
bar.SetWidth(0.08)
bar.GetTitleTextProperty().SetColor(0, 0, 0)
bar.GetLabelTextProperty().SetColor(0, 0, 0)

renderer = vtk.vtkRenderer()
for actor in (balls, pairs, box):
    renderer.AddActor(actor)
renderer.AddViewProp(bar)
renderer.SetBackground(1, 1, 1)
window = vtk.vtkRenderWindow()
window.SetOffScreenRendering(1)
window.AddRenderer(renderer)
window.SetSize(900, 1100)
camera = renderer.GetActiveCamera()
camera.SetFocalPoint(4, 4, 9)
camera.SetPosition(-14, -22, 16)
camera.SetViewUp(0, 0, 1)
renderer.ResetCamera()
camera.Zoom(1.25)
window.Render()
grab = vtk.vtkWindowToImageFilter()
grab.SetInput(window)
grab.Update()
png = vtk.vtkPNGWriter()
png.SetFileName(out)
png.SetInputConnection(grab.GetOutputPort())
png.Write()
