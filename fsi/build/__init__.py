"""Building a case: particle boxes (boxes), meshes, their mass properties and
sections (geometry), the particles of solids and of fluid volumes (solids),
the fluid fitted round solids (fluid_fitting), the CaseBuilder that joins
fluid, walls and bodies (case) and the checks made before a run
(preflight). Above fsi.sph and fsi.bodies."""
