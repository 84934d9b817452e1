"""Walking pattern generators on the 3D linear inverted pendulum: footstep plans, ZMP preview control, DCM.

- :mod:`~biped_balance.control.gait.footsteps`: footstep plans, their bounds (NAO's), support phases,
  the ZMP reference and the support polygons.
- :mod:`~biped_balance.control.gait.preview`: ZMP preview control of the cart-table model
  (Kajita et al., ICRA 2003).
- :mod:`~biped_balance.control.gait.dcm`: the DCM planner with continuous double support
  (Englsberger, Ott, Albu-Schaeffer, IEEE T-RO 2015).
- :mod:`~biped_balance.control.gait.step_adjustment`: online step location and timing adaptation by a
  small QP, solved with DAQP (Khadiv et al., IEEE T-RO 2020), optionally with the stance CoP as a decision
  variable (Khadiv et al., Humanoids 2016).
- :mod:`~biped_balance.control.gait.ceiling`: the physical ceiling of a push during a step, N-step
  capturability of the LIP with a finite foot and step bounds (Koolen et al., IJRR 2012).
- :mod:`~biped_balance.control.gait.placo_wpg`: Rhoban's placo walk pattern generator on the same
  footstep plans, to compare with (the optional ``walk-peers`` extra; imported only when called).

Pure numerics (no MuJoCo).  Code inside the package imports names from their modules.
"""
