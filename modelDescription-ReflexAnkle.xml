<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="ReflexAnkle"
  guid="{7fe20e71-b038-5eb9-fb89-90e0d2cffeee}"
  description="Reflex-controlled ankle muscles (tibialis anterior and soleus of both legs, Hill-type, with delayed reflex feedback of muscle length, velocity and force; Verdaasdonk et al.) as an actuator: joint angle and velocity in, muscle moment out"
  version="0.1.0"
  generationTool="reflex-stance 0.1.0"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="ReflexAnkle"
    canHandleVariableCommunicationStepSize="true"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="true"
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
    <ScalarVariable name="r" valueReference="8" description="Moment arm of both muscles about the ankle" causality="parameter" variability="fixed">
      <Real unit="m" start="0.04"/>
    </ScalarVariable>
    <!-- 9 -->
    <ScalarVariable name="l_m0" valueReference="9" description="Rest length of the muscle (CE plus SE)" causality="parameter" variability="fixed">
      <Real unit="m" start="0.305"/>
    </ScalarVariable>
    <!-- 10 -->
    <ScalarVariable name="l_t" valueReference="10" description="Tendon (SE slack) length" causality="parameter" variability="fixed">
      <Real unit="m" start="0.27"/>
    </ScalarVariable>
    <!-- 11 -->
    <ScalarVariable name="l_ce0" valueReference="11" description="Optimum CE length, normalised on l_m0" causality="parameter" variability="fixed">
      <Real start="0.1"/>
    </ScalarVariable>
    <!-- 12 -->
    <ScalarVariable name="l_cesh" valueReference="12" description="Width of the CE force-length curve, normalised on l_m0" causality="parameter" variability="fixed">
      <Real start="0.03"/>
    </ScalarVariable>
    <!-- 13 -->
    <ScalarVariable name="F_max" valueReference="13" description="Maximum isometric force of one muscle" causality="parameter" variability="fixed">
      <Real unit="N" start="8792.0"/>
    </ScalarVariable>
    <!-- 14 -->
    <ScalarVariable name="mv_er" valueReference="14" description="Scaling of the maximum contraction velocity with activation" causality="parameter" variability="fixed">
      <Real start="0.5"/>
    </ScalarVariable>
    <!-- 15 -->
    <ScalarVariable name="mv_vm" valueReference="15" description="Maximum contraction velocity of the unloaded CE, in l_m0 per second" causality="parameter" variability="fixed">
      <Real unit="1/s" start="2.0"/>
    </ScalarVariable>
    <!-- 16 -->
    <ScalarVariable name="mv_sh" valueReference="16" description="Curvature of the force-velocity relation" causality="parameter" variability="fixed">
      <Real start="0.2"/>
    </ScalarVariable>
    <!-- 17 -->
    <ScalarVariable name="mv_shl" valueReference="17" description="Shape of the lengthening part of the force-velocity relation" causality="parameter" variability="fixed">
      <Real start="0.5"/>
    </ScalarVariable>
    <!-- 18 -->
    <ScalarVariable name="mv_ml" valueReference="18" description="Maximum force gain of a lengthening muscle" causality="parameter" variability="fixed">
      <Real start="1.3"/>
    </ScalarVariable>
    <!-- 19 -->
    <ScalarVariable name="se_sh" valueReference="19" description="Curvature of the exponential SE spring" causality="parameter" variability="fixed">
      <Real start="4.4"/>
    </ScalarVariable>
    <!-- 20 -->
    <ScalarVariable name="se_xm" valueReference="20" description="SE extension at F_max, normalised on l_m0" causality="parameter" variability="fixed">
      <Real start="0.043"/>
    </ScalarVariable>
    <!-- 21 -->
    <ScalarVariable name="tau_ac" valueReference="21" description="Activation time constant (rising activation)" causality="parameter" variability="fixed">
      <Real unit="s" start="0.01133"/>
    </ScalarVariable>
    <!-- 22 -->
    <ScalarVariable name="tau_da" valueReference="22" description="Deactivation time constant (falling activation)" causality="parameter" variability="fixed">
      <Real unit="s" start="0.03158"/>
    </ScalarVariable>
    <!-- 23 -->
    <ScalarVariable name="theta" valueReference="23" description="Ankle angle of the body model, forward positive (the stance model&apos;s convention); continuous: held over a communication step, or following the Taylor polynomial of the derivatives a master sets with fmi2SetRealInputDerivatives (FMI 2.0; FMI 3.0 holds it)" causality="input" variability="continuous">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <!-- 24 -->
    <ScalarVariable name="omega" valueReference="24" description="Angular velocity of the body about the ankle; continuous: held over a communication step, or following the Taylor polynomial of the derivatives a master sets with fmi2SetRealInputDerivatives (FMI 2.0; FMI 3.0 holds it)" causality="input" variability="continuous">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <!-- 25 -->
    <ScalarVariable name="du_ta" valueReference="25" description="Neural input fluctuation added to u of the tibialis anterior" causality="input" variability="continuous">
      <Real start="0.0"/>
    </ScalarVariable>
    <!-- 26 -->
    <ScalarVariable name="du_sol" valueReference="26" description="Neural input fluctuation added to u of the soleus" causality="input" variability="continuous">
      <Real start="0.0"/>
    </ScalarVariable>
    <!-- 27 -->
    <ScalarVariable name="M_mus" valueReference="27" description="Net muscle moment of both legs about the ankle, positive tilts forward: apply it to the body" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 28 -->
    <ScalarVariable name="F_ta" valueReference="28" description="SE force of the tibialis anterior of one leg" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 29 -->
    <ScalarVariable name="F_sol" valueReference="29" description="SE force of the soleus of one leg" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 30 -->
    <ScalarVariable name="a_ta" valueReference="30" description="Active state of the tibialis anterior" causality="output" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <!-- 31 -->
    <ScalarVariable name="a_sol" valueReference="31" description="Active state of the soleus" causality="output" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <!-- 32 -->
    <ScalarVariable name="l_ce_ta" valueReference="32" description="CE length of the tibialis anterior" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- 33 -->
    <ScalarVariable name="l_ce_sol" valueReference="33" description="CE length of the soleus" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" displayUnit="mm"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="28" dependencies="24"/>
      <Unknown index="29" dependencies="24"/>
      <Unknown index="30" dependencies="24"/>
      <Unknown index="31" dependencies=""/>
      <Unknown index="32" dependencies=""/>
      <Unknown index="33" dependencies=""/>
      <Unknown index="34" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="28"/>
      <Unknown index="29"/>
      <Unknown index="30"/>
      <Unknown index="31"/>
      <Unknown index="32"/>
      <Unknown index="33"/>
      <Unknown index="34"/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
