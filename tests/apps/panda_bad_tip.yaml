# A URDF robot's scenario naming a link the URDF does not have.
robot: {urdf: ../../urdf/panda.urdf, tip: hand, joints: 7}
