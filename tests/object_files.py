"""Object files the tests write (so that no test depends on a file shipped for another)."""

#: A URDF of one 50 mm cube link: an object the sim loads but has no solid for.
CUBE_URDF = (
    '<robot name="thing"><link name="base"><collision><geometry>'
    '<box size="0.05 0.05 0.05"/></geometry></collision>'
    '<inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>'
    "</inertial></link></robot>"
)
