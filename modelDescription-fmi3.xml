<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="3.0"
  modelName="ReflexStance"
  instantiationToken="{9e24452d-7afd-d069-55b6-c2132995da22}"
  description="Human stance: inverted pendulum with tibialis anterior and soleus Hill-type muscles and delayed reflex feedback of muscle length, velocity and force (Verdaasdonk et al.)"
  version="0.1.0"
  generationTool="reflex-stance 0.1.0"
  variableNamingConvention="flat">

  <CoSimulation
    modelIdentifier="ReflexStance"
    canBeInstantiatedOnlyOncePerProcess="false"
    canGetAndSetFMUState="true"
    canSerializeFMUState="true"
    providesDirectionalDerivatives="false"
    providesAdjointDerivatives="false"
    canHandleVariableCommunicationStepSize="true"
    maxOutputDerivativeOrder="2"
    providesIntermediateUpdate="false"
    mightReturnEarlyFromDoStep="true"
    canReturnEarlyAfterIntermediateUpdate="false"
    hasEventMode="false"/>

  <UnitDefinitions>
    <Unit name="rad">
      <BaseUnit rad="1"/>
      <DisplayUnit name="deg" factor="57.29577951308232"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
      <DisplayUnit name="deg/s" factor="57.29577951308232"/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
      <DisplayUnit name="mm" factor="1000.0"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
      <DisplayUnit name="ms" factor="1000.0"/>
    </Unit>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2"/>
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="N.m/rad">
      <BaseUnit kg="1" m="2" s="-2" rad="-1"/>
      <DisplayUnit name="N.m/deg" factor="0.017453292519943295"/>
    </Unit>
    <Unit name="kg">
      <BaseUnit kg="1"/>
    </Unit>
    <Unit name="kg.m2">
      <BaseUnit kg="1" m="2"/>
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2"/>
    </Unit>
    <Unit name="1/m">
      <BaseUnit m="-1"/>
    </Unit>
    <Unit name="s/m">
      <BaseUnit m="-1" s="1"/>
    </Unit>
    <Unit name="1/N">
      <BaseUnit kg="-1" m="-1" s="2"/>
    </Unit>
    <Unit name="1/s">
      <BaseUnit s="-1"/>
    </Unit>
  </UnitDefinitions>

  <TypeDefinitions>
    <Float64Type name="s" unit="s"/>
    <Float64Type name="1/m" unit="1/m"/>
    <Float64Type name="s/m" unit="s/m"/>
    <Float64Type name="1/N" unit="1/N"/>
    <Float64Type name="rad shown in deg" unit="rad" displayUnit="deg"/>
    <Float64Type name="rad/s shown in deg/s" unit="rad/s" displayUnit="deg/s"/>
    <Float64Type name="kg" unit="kg"/>
    <Float64Type name="kg.m2" unit="kg.m2"/>
    <Float64Type name="m" unit="m"/>
    <Float64Type name="m/s2" unit="m/s2"/>
    <Float64Type name="N" unit="N"/>
    <Float64Type name="1/s" unit="1/s"/>
    <Float64Type name="N.m" unit="N.m"/>
    <Float64Type name="m shown in mm" unit="m" displayUnit="mm"/>
    <Float64Type name="rad/s" unit="rad/s"/>
    <Float64Type name="N.m/rad shown in N.m/deg" unit="N.m/rad" displayUnit="N.m/deg"/>
  </TypeDefinitions>

  <LogCategories>
    <Category name="logEvents" description="State changes of the instance: initialization, parameter changes, steps, the fall"/>
    <Category name="logStatusWarning" description="Calls that returned fmi3Warning"/>
    <Category name="logStatusDiscard" description="Calls that returned fmi3Discard (never: a failed step is an fmi3Error)"/>
    <Category name="logStatusError" description="Calls that returned fmi3Error, with the reason"/>
    <Category name="logStatusFatal" description="Calls that returned fmi3Fatal"/>
    <Category name="logAll" description="All of the above"/>
  </LogCategories>

  <DefaultExperiment startTime="0.0" stopTime="10.0" tolerance="1e-5" stepSize="0.001"/>

  <ModelVariables>
    <Float64 name="time" valueReference="1000000" description="Simulation time" causality="independent" variability="continuous" declaredType="s"/>
    <Float64 name="u" valueReference="0" description="Neural input of both muscles (co-contraction level), 0..1" causality="parameter" variability="tunable" start="0.1"/>
    <Float64 name="kp" valueReference="1" description="Reflex gain on muscle length (stretch reflex)" causality="parameter" variability="tunable" declaredType="1/m" start="50.0"/>
    <Float64 name="kv" valueReference="2" description="Reflex gain on muscle velocity" causality="parameter" variability="tunable" declaredType="s/m" start="10.0"/>
    <Float64 name="kf" valueReference="3" description="Reflex gain on muscle (SE) force, positive = positive feedback" causality="parameter" variability="tunable" declaredType="1/N" start="0.0"/>
    <Float64 name="tau" valueReference="4" description="Reflex time delay; history before the start time is the initial state" causality="parameter" variability="fixed" declaredType="s" start="0.05"/>
    <Float64 name="SC" valueReference="5" description="Steepness of the tanh smoothing of the activation and force-velocity switches (Appendix B)" causality="parameter" variability="fixed" start="1000.0"/>
    <Float64 name="n_legs" valueReference="6" description="Number of legs whose muscle pair acts on the pendulum" causality="parameter" variability="fixed" start="2.0"/>
    <Float64 name="a_min" valueReference="7" description="Floor of activation and excitation that keeps the CE equation finite" causality="parameter" variability="fixed" start="1e-5"/>
    <Float64 name="theta_0" valueReference="8" description="Initial ankle angle (forward positive), muscles at their upright equilibrium" causality="parameter" variability="fixed" declaredType="rad shown in deg" start="0.0"/>
    <Float64 name="omega_0" valueReference="9" description="Initial angular velocity of the body about the ankle" causality="parameter" variability="fixed" declaredType="rad/s shown in deg/s" start="0.0"/>
    <Float64 name="theta_fall" valueReference="10" description="Angle beyond which the body counts as fallen: the step ends with fmi2Discard" causality="parameter" variability="fixed" declaredType="rad shown in deg" start="0.5"/>
    <Float64 name="mass" valueReference="11" description="Body mass" causality="parameter" variability="fixed" declaredType="kg" start="80.0"/>
    <Float64 name="inertia" valueReference="12" description="Mass moment of inertia of the body about the ankles" causality="parameter" variability="fixed" declaredType="kg.m2" start="121.6"/>
    <Float64 name="l_com" valueReference="13" description="Distance from the ankles to the centre of mass" causality="parameter" variability="fixed" declaredType="m" start="1.0"/>
    <Float64 name="g" valueReference="14" description="Gravitational acceleration" causality="parameter" variability="fixed" declaredType="m/s2" start="9.81"/>
    <Float64 name="r" valueReference="15" description="Moment arm of both muscles about the ankle" causality="parameter" variability="fixed" declaredType="m" start="0.04"/>
    <Float64 name="l_m0" valueReference="16" description="Rest length of the muscle (CE plus SE)" causality="parameter" variability="fixed" declaredType="m" start="0.305"/>
    <Float64 name="l_t" valueReference="17" description="Tendon (SE slack) length" causality="parameter" variability="fixed" declaredType="m" start="0.27"/>
    <Float64 name="l_ce0" valueReference="18" description="Optimum CE length, normalised on l_m0" causality="parameter" variability="fixed" start="0.1"/>
    <Float64 name="l_cesh" valueReference="19" description="Width of the CE force-length curve, normalised on l_m0" causality="parameter" variability="fixed" start="0.03"/>
    <Float64 name="F_max" valueReference="20" description="Maximum isometric force of one muscle" causality="parameter" variability="fixed" declaredType="N" start="8792.0"/>
    <Float64 name="mv_er" valueReference="21" description="Scaling of the maximum contraction velocity with activation" causality="parameter" variability="fixed" start="0.5"/>
    <Float64 name="mv_vm" valueReference="22" description="Maximum contraction velocity of the unloaded CE, in l_m0 per second" causality="parameter" variability="fixed" declaredType="1/s" start="2.0"/>
    <Float64 name="mv_sh" valueReference="23" description="Curvature of the force-velocity relation" causality="parameter" variability="fixed" start="0.2"/>
    <Float64 name="mv_shl" valueReference="24" description="Shape of the lengthening part of the force-velocity relation" causality="parameter" variability="fixed" start="0.5"/>
    <Float64 name="mv_ml" valueReference="25" description="Maximum force gain of a lengthening muscle" causality="parameter" variability="fixed" start="1.3"/>
    <Float64 name="se_sh" valueReference="26" description="Curvature of the exponential SE spring" causality="parameter" variability="fixed" start="4.4"/>
    <Float64 name="se_xm" valueReference="27" description="SE extension at F_max, normalised on l_m0" causality="parameter" variability="fixed" start="0.043"/>
    <Float64 name="tau_ac" valueReference="28" description="Activation time constant (rising activation)" causality="parameter" variability="fixed" declaredType="s" start="0.01133"/>
    <Float64 name="tau_da" valueReference="29" description="Deactivation time constant (falling activation)" causality="parameter" variability="fixed" declaredType="s" start="0.03158"/>
    <Float64 name="M_p" valueReference="30" description="Perturbation moment about the ankle (Eq. 1), positive tilts forward; held between communication points (pushes)" causality="input" variability="discrete" declaredType="N.m" start="0.0"/>
    <Float64 name="du_ta" valueReference="31" description="Neural input fluctuation added to u of the tibialis anterior" causality="input" variability="continuous" start="0.0"/>
    <Float64 name="du_sol" valueReference="32" description="Neural input fluctuation added to u of the soleus" causality="input" variability="continuous" start="0.0"/>
    <Float64 name="theta" valueReference="33" description="Ankle angle of the body from vertical, forward positive" causality="output" variability="continuous" initial="calculated" declaredType="rad shown in deg"/>
    <Float64 name="omega" valueReference="34" description="Angular velocity of the body about the ankle" causality="output" variability="continuous" initial="calculated" declaredType="rad/s shown in deg/s"/>
    <Float64 name="a_ta" valueReference="35" description="Active state of the tibialis anterior" causality="output" variability="continuous" initial="calculated"/>
    <Float64 name="a_sol" valueReference="36" description="Active state of the soleus" causality="output" variability="continuous" initial="calculated"/>
    <Float64 name="l_ce_ta" valueReference="37" description="CE length of the tibialis anterior" causality="output" variability="continuous" initial="calculated" declaredType="m shown in mm"/>
    <Float64 name="l_ce_sol" valueReference="38" description="CE length of the soleus" causality="output" variability="continuous" initial="calculated" declaredType="m shown in mm"/>
    <Float64 name="F_ta" valueReference="39" description="SE force of the tibialis anterior of one leg" causality="output" variability="continuous" initial="calculated" declaredType="N"/>
    <Float64 name="F_sol" valueReference="40" description="SE force of the soleus of one leg" causality="output" variability="continuous" initial="calculated" declaredType="N"/>
    <Float64 name="M_mus" valueReference="41" description="Net muscle moment of both legs about the ankle, positive tilts forward" causality="output" variability="continuous" initial="calculated" declaredType="N.m"/>
    <Float64 name="lambda_re" valueReference="42" description="Real part of the rightmost characteristic root of the linearised DDE (negative = stable)" causality="calculatedParameter" variability="tunable" initial="calculated" declaredType="1/s"/>
    <Float64 name="lambda_im" valueReference="43" description="Imaginary part (&gt;= 0) of the rightmost characteristic root" causality="calculatedParameter" variability="tunable" initial="calculated" declaredType="rad/s"/>
    <Float64 name="kp_min" valueReference="44" description="Fold gain: the smallest kp giving positive ankle stiffness at the current u and kf" causality="calculatedParameter" variability="tunable" initial="calculated" declaredType="1/m"/>
    <Float64 name="K_ankle" valueReference="45" description="Total static ankle stiffness, muscles plus gravity" causality="calculatedParameter" variability="tunable" initial="calculated" declaredType="N.m/rad shown in N.m/deg"/>
    <Float64 name="M_ext" valueReference="46" description="External moment about the ankle from a coupled model (exoskeleton, platform controller), added to M_p, positive tilts forward; continuous: held over a communication step, or following the Taylor polynomial of the derivatives a master sets with fmi2SetRealInputDerivatives (FMI 2.0; FMI 3.0 holds it)" causality="input" variability="continuous" declaredType="N.m" start="0.0"/>
  </ModelVariables>

  <ModelStructure>
    <Output valueReference="33" dependencies=""/>
    <Output valueReference="34" dependencies=""/>
    <Output valueReference="35" dependencies=""/>
    <Output valueReference="36" dependencies=""/>
    <Output valueReference="37" dependencies=""/>
    <Output valueReference="38" dependencies=""/>
    <Output valueReference="39" dependencies=""/>
    <Output valueReference="40" dependencies=""/>
    <Output valueReference="41" dependencies=""/>
    <InitialUnknown valueReference="33"/>
    <InitialUnknown valueReference="34"/>
    <InitialUnknown valueReference="35"/>
    <InitialUnknown valueReference="36"/>
    <InitialUnknown valueReference="37"/>
    <InitialUnknown valueReference="38"/>
    <InitialUnknown valueReference="39"/>
    <InitialUnknown valueReference="40"/>
    <InitialUnknown valueReference="41"/>
    <InitialUnknown valueReference="42"/>
    <InitialUnknown valueReference="43"/>
    <InitialUnknown valueReference="44"/>
    <InitialUnknown valueReference="45"/>
  </ModelStructure>

</fmiModelDescription>
