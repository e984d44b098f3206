<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="ReflexStance"
  guid="{6c455068-a739-bfbb-c8ce-6199d478ea2a}"
  description="Human stance: inverted pendulum with tibialis anterior and soleus Hill-type muscles and delayed reflex feedback of muscle length, velocity and force (Verdaasdonk et al.)"
  version="0.1.0"
  generationTool="reflex-stance 0.1.0"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="ReflexStance"
    canHandleVariableCommunicationStepSize="true"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="false"
    canInterpolateInputs="true"
    maxOutputDerivativeOrder="2"/>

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

  <LogCategories>
    <Category name="logEvents" description="State changes of the instance: initialization, parameter changes, steps"/>
    <Category name="logStatusWarning" description="Calls that returned fmi2Warning"/>
    <Category name="logStatusDiscard" description="Calls that returned fmi2Discard (the body fell, the integrator gave up)"/>
    <Category name="logStatusError" description="Calls that returned fmi2Error, with the reason"/>
    <Category name="logStatusFatal" description="Calls that returned fmi2Fatal"/>
    <Category name="logStatusPending" description="Calls that returned fmi2Pending (never: steps are synchronous)"/>
    <Category name="logAll" description="All of the above"/>
  </LogCategories>

  <DefaultExperiment startTime="0.0" stopTime="10.0" tolerance="1e-5" stepSize="0.001"/>

  <ModelVariables>
    <!-- 0 -->
    <ScalarVariable name="u" valueReference="0" description="Neural input of both muscles (co-contraction level), 0..1" causality="parameter" variability="tunable">
      <Real start="0.1"/>
    </ScalarVariable>
    <!-- 1 -->
    <ScalarVariable name="kp" valueReference="1" description="Reflex gain on muscle length (stretch reflex)" causality="parameter" variability="tunable">
      <Real unit="1/m" start="50.0"/>
    </ScalarVariable>
    <!-- 2 -->
    <ScalarVariable name="kv" valueReference="2" description="Reflex gain on muscle velocity" causality="parameter" variability="tunable">
      <Real unit="s/m" start="10.0"/>
    </ScalarVariable>
    <!-- 3 -->
    <ScalarVariable name="kf" valueReference="3" description="Reflex gain on muscle (SE) force, positive = positive feedback" causality="parameter" variability="tunable">
      <Real unit="1/N" start="0.0"/>
    </ScalarVariable>
    <!-- 4 -->
    <ScalarVariable name="tau" valueReference="4" description="Reflex time delay; history before the start time is the initial state" causality="parameter" variability="fixed">
      <Real unit="s" start="0.05"/>
    </ScalarVariable>
    <!-- 5 -->
    <ScalarVariable name="SC" valueReference="5" description="Steepness of the tanh smoothing of the activation and force-velocity switches (Appendix B)" causality="parameter" variability="fixed">
      <Real start="1000.0"/>
    </ScalarVariable>
    <!-- 6 -->
    <ScalarVariable name="n_legs" valueReference="6" description="Number of legs whose muscle pair acts on the pendulum" causality="parameter" variability="fixed">
      <Real start="2.0"/>
    </ScalarVariable>
    <!-- 7 -->
    <ScalarVariable name="a_min" valueReference="7" description="Floor of activation and excitation that keeps the CE equation finite" causality="parameter" variability="fixed">
      <Real start="1e-5"/>
    </ScalarVariable>
    <!-- 8 -->
    <ScalarVariable name="theta_0" valueReference="8" description="Initial ankle angle (forward positive), muscles at their upright equilibrium" causality="parameter" variability="fixed">
      <Real unit="rad" displayUnit="deg" start="0.0"/>
    </ScalarVariable>
    <!-- 9 -->
    <ScalarVariable name="omega_0" valueReference="9" description="Initial angular velocity of the body about the ankle" causality="parameter" variability="fixed">
      <Real unit="rad/s" displayUnit="deg/s" start="0.0"/>
    </ScalarVariable>
    <!-- 10 -->
    <ScalarVariable name="theta_fall" valueReference="10" description="Angle beyond which the body counts as fallen: the step ends with fmi2Discard" causality="parameter" variability="fixed">
      <Real unit="rad" displayUnit="deg" start="0.5"/>
    </ScalarVariable>
    <!-- 11 -->
    <ScalarVariable name="mass" valueReference="11" description="Body mass" causality="parameter" variability="fixed">
      <Real unit="kg" start="80.0"/>
    </ScalarVariable>
    <!-- 12 -->
    <ScalarVariable name="inertia" valueReference="12" description="Mass moment of inertia of the body about the ankles" causality="parameter" variability="fixed">
      <Real unit="kg.m2" start="121.6"/>
    </ScalarVariable>
    <!-- 13 -->
    <ScalarVariable name="l_com" valueReference="13" description="Distance from the ankles to the centre of mass" causality="parameter" variability="fixed">
      <Real unit="m" start="1.0"/>
    </ScalarVariable>
    <!-- 14 -->
    <ScalarVariable name="g" valueReference="14" description="Gravitational acceleration" causality="parameter" variability="fixed">
      <Real unit="m/s2" start="9.81"/>
    </ScalarVariable>
    <!-- 15 -->
    <ScalarVariable name="r" valueReference="15" description="Moment arm of both muscles about the ankle" causality="parameter" variability="fixed">
      <Real unit="m" start="0.04"/>
    </ScalarVariable>
    <!-- 16 -->
    <ScalarVariable name="l_m0" valueReference="16" description="Rest length of the muscle (CE plus SE)" causality="parameter" variability="fixed">
      <Real unit="m" start="0.305"/>
    </ScalarVariable>
    <!-- 17 -->
    <ScalarVariable name="l_t" valueReference="17" description="Tendon (SE slack) length" causality="parameter" variability="fixed">
      <Real unit="m" start="0.27"/>
    </ScalarVariable>
    <!-- 18 -->
    <ScalarVariable name="l_ce0" valueReference="18" description="Optimum CE length, normalised on l_m0" causality="parameter" variability="fixed">
      <Real start="0.1"/>
    </ScalarVariable>
    <!-- 19 -->
    <ScalarVariable name="l_cesh" valueReference="19" description="Width of the CE force-length curve, normalised on l_m0" causality="parameter" variability="fixed">
      <Real start="0.03"/>
    </ScalarVariable>
    <!-- 20 -->
    <ScalarVariable name="F_max" valueReference="20" description="Maximum isometric force of one muscle" causality="parameter" variability="fixed">
      <Real unit="N" start="8792.0"/>
    </ScalarVariable>
    <!-- 21 -->
    <ScalarVariable name="mv_er" valueReference="21" description="Scaling of the maximum contraction velocity with activation" causality="parameter" variability="fixed">
      <Real start="0.5"/>
    </ScalarVariable>
    <!-- 22 -->
    <ScalarVariable name="mv_vm" valueReference="22" description="Maximum contraction velocity of the unloaded CE, in l_m0 per second" causality="parameter" variability="fixed">
      <Real unit="1/s" start="2.0"/>
    </ScalarVariable>
    <!-- 23 -->
    <ScalarVariable name="mv_sh" valueReference="23" description="Curvature of the force-velocity relation" causality="parameter" variability="fixed">
      <Real start="0.2"/>
    </ScalarVariable>
    <!-- 24 -->
    <ScalarVariable name="mv_shl" valueReference="24" description="Shape of the lengthening part of the force-velocity relation" causality="parameter" variability="fixed">
      <Real start="0.5"/>
    </ScalarVariable>
    <!-- 25 -->
    <ScalarVariable name="mv_ml" valueReference="25" description="Maximum force gain of a lengthening muscle" causality="parameter" variability="fixed">
      <Real start="1.3"/>
    </ScalarVariable>
    <!-- 26 -->
    <ScalarVariable name="se_sh" valueReference="26" description="Curvature of the exponential SE spring" causality="parameter" variability="fixed">
      <Real start="4.4"/>
    </ScalarVariable>
    <!-- 27 -->
    <ScalarVariable name="se_xm" valueReference="27" description="SE extension at F_max, normalised on l_m0" causality="parameter" variability="fixed">
      <Real start="0.043"/>
    </ScalarVariable>
    <!-- 28 -->
    <ScalarVariable name="tau_ac" valueReference="28" description="Activation time constant (rising activation)" causality="parameter" variability="fixed">
      <Real unit="s" start="0.01133"/>
    </ScalarVariable>
    <!-- 29 -->
    <ScalarVariable name="tau_da" valueReference="29" description="Deactivation time constant (falling activation)" causality="parameter" variability="fixed">
      <Real unit="s" start="0.03158"/>
    </ScalarVariable>
    <!-- 30 -->
    <ScalarVariable name="M_p" valueReference="30" description="Perturbation moment about the ankle (Eq. 1), positive tilts forward; held between communication points (pushes)" causality="input" variability="discrete">
      <Real unit="N.m" start="0.0"/>
    </ScalarVariable>
    <!-- 31 -->
    <ScalarVariable name="du_ta" valueReference="31" description="Neural input fluctuation added to u of the tibialis anterior" causality="input" variability="continuous">
      <Real start="0.0"/>
    </ScalarVariable>
    <!-- 32 -->
    <ScalarVariable name="du_sol" valueReference="32" description="Neural input fluctuation added to u of the soleus" causality="input" variability="continuous">
      <Real start="0.0"/>
    </ScalarVariable>
    <!-- 33 -->
    <ScalarVariable name="theta" valueReference="33" description="Ankle angle of the body from vertical, forward positive" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- 34 -->
    <ScalarVariable name="omega" valueReference="34" description="Angular velocity of the body about the ankle" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s" displayUnit="deg/s"/>
    </ScalarVariable>
    <!-- 35 -->
    <ScalarVariable name="a_ta" valueReference="35" description="Active state of the tibialis anterior" causality="output" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <!-- 36 -->
    <ScalarVariable name="a_sol" valueReference="36" description="Active state of the soleus" causality="output" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <!-- 37 -->
    <ScalarVariable name="l_ce_ta" valueReference="37" description="CE length of the tibialis anterior" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 38 -->
    <ScalarVariable name="l_ce_sol" valueReference="38" description="CE length of the soleus" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 39 -->
    <ScalarVariable name="F_ta" valueReference="39" description="SE force of the tibialis anterior of one leg" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 40 -->
    <ScalarVariable name="F_sol" valueReference="40" description="SE force of the soleus of one leg" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 41 -->
    <ScalarVariable name="M_mus" valueReference="41" description="Net muscle moment of both legs about the ankle, positive tilts forward" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 42 -->
    <ScalarVariable name="lambda_re" valueReference="42" description="Real part of the rightmost characteristic root of the linearised DDE (negative = stable)" causality="calculatedParameter" variability="tunable" initial="calculated">
      <Real unit="1/s"/>
    </ScalarVariable>
    <!-- 43 -->
    <ScalarVariable name="lambda_im" valueReference="43" description="Imaginary part (&gt;= 0) of the rightmost characteristic root" causality="calculatedParameter" variability="tunable" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- 44 -->
    <ScalarVariable name="kp_min" valueReference="44" description="Fold gain: the smallest kp giving positive ankle stiffness at the current u and kf" causality="calculatedParameter" variability="tunable" initial="calculated">
      <Real unit="1/m"/>
    </ScalarVariable>
    <!-- 45 -->
    <ScalarVariable name="K_ankle" valueReference="45" description="Total static ankle stiffness, muscles plus gravity" causality="calculatedParameter" variability="tunable" initial="calculated">
      <Real unit="N.m/rad" displayUnit="N.m/deg"/>
    </ScalarVariable>
    <!-- 46 -->
    <ScalarVariable name="M_ext" valueReference="46" description="External moment about the ankle from a coupled model (exoskeleton, platform controller), added to M_p, positive tilts forward; continuous: held over a communication step, or following the Taylor polynomial of the derivatives a master sets with fmi2SetRealInputDerivatives (FMI 2.0; FMI 3.0 holds it)" causality="input" variability="continuous">
      <Real unit="N.m" start="0.0"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="34" dependencies=""/>
      <Unknown index="35" dependencies=""/>
      <Unknown index="36" dependencies=""/>
      <Unknown index="37" dependencies=""/>
      <Unknown index="38" dependencies=""/>
      <Unknown index="39" dependencies=""/>
      <Unknown index="40" dependencies=""/>
      <Unknown index="41" dependencies=""/>
      <Unknown index="42" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="34"/>
      <Unknown index="35"/>
      <Unknown index="36"/>
      <Unknown index="37"/>
      <Unknown index="38"/>
      <Unknown index="39"/>
      <Unknown index="40"/>
      <Unknown index="41"/>
      <Unknown index="42"/>
      <Unknown index="43"/>
      <Unknown index="44"/>
      <Unknown index="45"/>
      <Unknown index="46"/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
