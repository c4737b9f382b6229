#include <mujoco/mujoco.h>
#include <GL/osmesa.h>
