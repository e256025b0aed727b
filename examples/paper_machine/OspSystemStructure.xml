<?xml version="1.0" encoding="utf-8"?>
<OspSystemStructure xmlns="http://opensimulationplatform.com/MSMI/OSPSystemStructure" version="0.1">
  <StartTime>0.0</StartTime>
  <BaseStepSize>0.1</BaseStepSize>
  <Algorithm>fixedStep</Algorithm>
  <Simulators>
    <Simulator name="creping" source="../../dist/CrepingUnit.fmu" stepSize="0.1">
      <InitialValues>
        <InitialValue variable="fidelity">
          <Integer value="0"/>
        </InitialValue>
        <InitialValue variable="creping_angle">
          <Real value="1.3962634015954636"/>
        </InitialValue>
        <InitialValue variable="basis_weight">
          <Real value="0.02"/>
        </InitialValue>
      </InitialValues>
    </Simulator>
    <Simulator name="drive" source="../../dist/YankeeReelDrive.fmu" stepSize="0.1">
      <InitialValues>
        <InitialValue variable="yankee_speed_setpoint">
          <Real value="20.0"/>
        </InitialValue>
      </InitialValues>
    </Simulator>
    <Simulator name="spray" source="../../dist/SprayBoom.fmu" stepSize="0.1">
      <InitialValues>
        <InitialValue variable="spray_rate">
          <Real value="3e-05"/>
        </InitialValue>
      </InitialValues>
    </Simulator>
    <Simulator name="controller" source="../../dist/StretchController.fmu" stepSize="0.1">
      <InitialValues>
        <InitialValue variable="creping_ratio_base">
          <Real value="0.2"/>
        </InitialValue>
        <InitialValue variable="stretch_target">
          <Real value="0.4"/>
        </InitialValue>
      </InitialValues>
    </Simulator>
  </Simulators>
  <Connections>
    <VariableConnection>
      <Variable simulator="drive" name="yankee_speed"/>
      <Variable simulator="creping" name="yankee_speed"/>
    </VariableConnection>
    <VariableConnection>
      <Variable simulator="drive" name="creping_ratio"/>
      <Variable simulator="creping" name="creping_ratio"/>
    </VariableConnection>
    <VariableConnection>
      <Variable simulator="spray" name="adhesion_energy"/>
      <Variable simulator="creping" name="adhesion_energy"/>
    </VariableConnection>
    <VariableConnection>
      <Variable simulator="creping" name="stretch"/>
      <Variable simulator="controller" name="stretch"/>
    </VariableConnection>
    <VariableConnection>
      <Variable simulator="controller" name="creping_ratio_setpoint"/>
      <Variable simulator="drive" name="creping_ratio_setpoint"/>
    </VariableConnection>
  </Connections>
</OspSystemStructure>
