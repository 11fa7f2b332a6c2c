// Registers tombo's engine plugins when MuJoCo loads this library (mj_loadPluginLibrary).
#include <mujoco/mujoco.h>

void tombo_register_air(void);
void tombo_register_wings(void);

// MuJoCo's default warning handler appends to MUJOCO_LOG.TXT in the working directory and
// prints to stdout. tombo's batches hold diverging simulations by design (each is scored as
// failed from its warning counters, mjData.warning, which MuJoCo keeps either way), so a
// handler that drops the message is installed, unless the program set its own.
static void tombo_quiet_warning(const char* msg) {
  (void)msg;
}

mjPLUGIN_LIB_INIT(tombo) {
  tombo_register_air();
  tombo_register_wings();
  if (!mju_user_warning) {
    mju_user_warning = tombo_quiet_warning;
  }
}
